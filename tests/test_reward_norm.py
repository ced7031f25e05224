"""policy.reward_norm: intrinsic rewards divided by the running std of their discounted return."""
from __future__ import annotations

import numpy as np
import pytest
import torch
import toy
from gymnasium import spaces

from hx.cli.validation import validate
from hx.core.config import ConfigError
from hx.policies.disagreement_diff import DifferentiableDisagreement
from hx.policies.sac_imagination import ImaginationSAC
from hx.rewards import Variance
from hx.rewards.normalization import START_COUNT, ReturnNormalizer, RewardNorm, discounted_returns
from hx.sb3.imagination_env import ImaginationVecEnv


def box(dim):
    return spaces.Box(-1.0, 1.0, (dim,), np.float32)


def pathak_divisor(rewards: np.ndarray, gamma: float) -> float:
    """Written from the description of Pathak et al.'s normalization, independently of hx's code:
    per env the forward filter ``rff = rff * gamma + r``, every step's filtered values collected over
    the whole (T, n) rollout, then one update of a RunningMeanStd (mean 0, var 1, count 1e-4) with
    all T * n of them; the divisor is ``sqrt(var)``."""
    rff = np.zeros(rewards.shape[1])
    filtered = []
    for row in rewards:
        rff = rff * gamma + row
        filtered.append(rff.copy())
    x = np.concatenate(filtered)
    mean, var, count = 0.0, 1.0, 1e-4
    bm, bv, bc = x.mean(), x.var(), x.size
    delta, tot = bm - mean, count + bc
    m2 = var * count + bv * bc + delta**2 * count * bc / tot
    return float(np.sqrt(m2 / tot))


def test_step_by_step_moments_equal_one_update_over_the_whole_rollout():
    rng = np.random.default_rng(3)
    rewards = rng.gamma(2.0, 0.01, size=(40, 6))  # (T, n) positive, small: a variance reward's units
    norm = ReturnNormalizer(gamma=0.99)
    for row in rewards:
        norm.observe_stream(torch.as_tensor(row))
    assert norm.divisor() == pytest.approx(pathak_divisor(rewards, 0.99), rel=1e-9)
    assert norm.count == pytest.approx(START_COUNT + rewards.size)


def test_the_normalized_reward_does_not_depend_on_the_reward_units():
    rng = np.random.default_rng(0)
    rewards = torch.as_tensor(rng.gamma(2.0, 1.0, size=(30, 4)))
    small, large = ReturnNormalizer(), ReturnNormalizer()
    seen_small, seen_large = [], []
    for row in rewards:
        small.observe_stream(row * 0.1)
        large.observe_stream(row * 100.0)
        seen_small.append(row * 0.1 / small.divisor())
        seen_large.append(row * 100.0 / large.divisor())
    # the start count of 1e-4 pseudo-samples at var 1 is the only trace of the units left: it weighs
    # 1e-4 / (n var) against the data, about 3e-4 at the first step here
    torch.testing.assert_close(torch.stack(seen_small), torch.stack(seen_large), rtol=2e-3, atol=0)
    assert float(torch.stack(seen_large).std()) == pytest.approx(float(torch.stack(seen_small).std()), rel=2e-3)


def test_a_constant_stream_has_the_variance_of_its_discounted_sums():
    norm = ReturnNormalizer(gamma=0.5)
    for _ in range(3):
        norm.observe_stream(torch.ones(1))
    sums = np.array([1.0, 1.5, 1.75])  # 1, 1 + 0.5, 1 + 0.5 + 0.25
    assert norm.mean == pytest.approx(sums.mean(), rel=1e-4)
    assert norm.var == pytest.approx(sums.var(), rel=1e-3)
    torch.testing.assert_close(discounted_returns(torch.ones(3), 0.5), torch.tensor(sums, dtype=torch.float64))


def test_state_round_trip_and_a_new_stream_count():
    norm = ReturnNormalizer(0.9)
    norm.observe_stream(torch.tensor([1.0, 2.0]))
    copy = ReturnNormalizer()
    copy.set_state(norm.get_state())
    for n in (norm, copy):
        n.observe_stream(torch.tensor([0.5, 0.5]))
    assert copy.divisor() == norm.divisor() and copy.gamma == 0.9
    norm.observe_stream(torch.tensor([1.0, 1.0, 1.0]))  # three streams now: fresh returns
    assert norm.returns is not None and norm.returns.tolist() == [1.0, 1.0, 1.0]


def test_the_setting_checks_its_values():
    assert RewardNorm.create(None).make() is None
    assert isinstance(RewardNorm.create({"kind": "return_std", "gamma": 0.9}).make(), ReturnNormalizer)
    with pytest.raises(ConfigError, match=r"kind=.std.*none or return_std"):
        RewardNorm(kind="std")
    with pytest.raises(ConfigError, match=r"gamma=1\.5"):
        RewardNorm(kind="return_std", gamma=1.5)


def test_the_imagined_rewards_sb3_sees_are_divided_by_the_running_std():
    model, obs, _, _ = toy.fitted()
    plain = ImaginationVecEnv(box(toy.OBS), box(toy.ACT), n_actors=5, horizon=3, reward_scale=2.0, seed=0)
    norm = ReturnNormalizer()
    scaled = ImaginationVecEnv(box(toy.OBS), box(toy.ACT), n_actors=5, horizon=3, reward_scale=2.0, seed=0,
                               normalizer=norm)
    models = model.sample()
    reference = ReturnNormalizer()
    for venv in (plain, scaled):
        venv.set_models(models, Variance(), obs)
        venv.reset()
    for _ in range(3):
        action = np.zeros((5, toy.ACT), np.float32)
        _, raw, _, _ = plain.step(action)
        _, seen, _, _ = scaled.step(action)
        reference.observe_stream(torch.as_tensor(raw / 2.0))
        np.testing.assert_allclose(seen, raw / reference.divisor(), rtol=1e-5)
    assert norm.divisor() == pytest.approx(reference.divisor(), rel=1e-5)
    assert scaled.mean_reward() == pytest.approx(plain.mean_reward())  # the log keeps the raw reward


def test_the_policies_take_the_setting_and_checkpoint_its_state():
    model, obs, act, next_obs = toy.fitted()
    policy = ImaginationSAC(observation_space=box(toy.OBS), action_space=box(toy.ACT), model=model,
                            reward=Variance(), n_actors=4, horizon=2, episodes=1, random_episodes=1,
                            updates_per_episode=1, real_updates=2, reward_norm={"kind": "return_std"})
    policy.update(toy.buffer_of(obs, act, next_obs), obs[0].numpy())
    assert policy.normalizer is not None and policy.normalizer.observed
    state = policy.get_state()
    assert state["reward_norm"]["count"] == policy.normalizer.count
    diff = DifferentiableDisagreement(observation_space=box(toy.OBS), action_space=box(toy.ACT), model=model,
                                      reward=Variance(), updates=2, batch_size=8,
                                      reward_norm={"kind": "return_std"})
    diff.update(toy.buffer_of(obs, act, next_obs))
    assert diff.normalizer is not None and diff.normalizer.count == pytest.approx(START_COUNT + 16)
    again = DifferentiableDisagreement(observation_space=box(toy.OBS), action_space=box(toy.ACT), model=model,
                                       reward=Variance(), updates=2, batch_size=8, reward_norm={"kind": "return_std"})
    again.set_state(diff.get_state())
    assert again.normalizer is not None and again.normalizer.divisor() == diff.normalizer.divisor()


@pytest.mark.parametrize("method", ["ours", "disagreement", "disagreement_diff", "max"])
def test_every_model_based_method_composes_with_the_fair_protocol(compose_cfg, method):
    cfg = compose_cfg(["env=acrobot", f"method={method}", "policy/reward_norm=return_std"])
    validate(cfg)
    assert cfg.policy.reward_norm.kind == "return_std"
    assert compose_cfg(["env=acrobot", f"method={method}"]).policy.reward_norm.kind == "none"


def test_a_bad_kind_is_refused_with_its_key(compose_cfg):
    cfg = compose_cfg(["env=acrobot", "method=ours", "policy.reward_norm.kind=std"])
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    assert "policy.reward_norm.kind='std'" in str(err.value) and "none or return_std" in str(err.value)
