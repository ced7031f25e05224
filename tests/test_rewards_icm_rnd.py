"""The icm and rnd intrinsic rewards: definitions, batching, scale, and RND's training behaviour."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf

from hx.core.config import build
from hx.models.ensemble import Ensemble
from hx.models.prediction import Prediction
from hx.rewards import ICM, RND

CONF = Path(__file__).resolve().parents[1] / "conf" / "reward"
E, B, D = 5, 4, 3


def members_around(centre: torch.Tensor, spread: float, seed: int = 0) -> torch.Tensor:
    """(E, B, D) member predictions around ``centre: (B, D)`` whose mean is exactly ``centre``."""
    g = torch.Generator().manual_seed(seed)
    offsets = torch.randn(E, *centre.shape, generator=g, dtype=centre.dtype)
    offsets = offsets - offsets.mean(0)  # zero-mean across members
    return centre + spread * offsets


# ---- ICM -------------------------------------------------------------------------------------
def test_icm_declared_needs():
    assert ICM.needs_next_obs and ICM.needs_model and not ICM.needs_variance and ICM.min_members == 1


def test_icm_zero_when_mean_prediction_is_the_observed_next_state():
    s_next = torch.randn(B, D, dtype=torch.float64)
    pred = Prediction(mean=torch.zeros(E, B, D), var=None, next_obs=members_around(s_next, 2.0),
                      scale=torch.tensor([0.5, 1.0, 3.0]))
    out = ICM()(pred, s_next)
    assert out.shape == (B,)
    assert out.abs().max() < 1e-12


def test_icm_hand_computed_with_scale_and_without():
    # E = 2, B = 1, d = 2: members predict (1, 2) and (3, 6) -> mean (2, 4); s' = (0, 1)
    next_obs = torch.tensor([[[1.0, 2.0]], [[3.0, 6.0]]])  # (2, 1, 2)
    s_next = torch.tensor([[0.0, 1.0]])
    mean = torch.zeros(2, 1, 2)
    # error (2, 3); scale (2, 0.5) -> normalized (1, 6) -> 1 + 36
    scaled = ICM()(Prediction(mean=mean, var=None, next_obs=next_obs, scale=torch.tensor([2.0, 0.5])), s_next)
    torch.testing.assert_close(scaled, torch.tensor([37.0]))
    # no scale: env units, 4 + 9
    plain = ICM()(Prediction(mean=mean, var=None, next_obs=next_obs), s_next)
    torch.testing.assert_close(plain, torch.tensor([13.0]))


def test_icm_is_batched_items_match_one_by_one():
    g = torch.Generator().manual_seed(1)
    next_obs = torch.randn(E, B, D, generator=g)
    s_next = torch.randn(B, D, generator=g)
    scale = torch.rand(D, generator=g) + 0.2
    full = ICM()(Prediction(mean=next_obs, var=None, next_obs=next_obs, scale=scale), s_next)
    one_by_one = torch.cat([
        ICM()(Prediction(mean=next_obs[:, b:b + 1], var=None, next_obs=next_obs[:, b:b + 1], scale=scale),
              s_next[b:b + 1])
        for b in range(B)
    ])
    torch.testing.assert_close(full, one_by_one)


def test_icm_equals_error_in_the_models_normalized_output_space():
    """With a real model (target=delta): sum_d (mean_i mu_i - normalize(s' - s))^2."""
    torch.manual_seed(0)
    n, d, a = 64, 3, 2
    obs, act = torch.randn(n, d), torch.randn(n, a)
    s_next = obs + 3.0 * torch.randn(n, d) * torch.tensor([0.1, 1.0, 10.0])
    model = Ensemble(obs_dim=d, act_dim=a, ensemble_size=E, hidden_sizes=[16], fit={"steps": 5})
    model.fit(obs, act, s_next)
    pred = model.sample().predict(obs, act)
    assert pred.scale is not None
    expected = (pred.mean.mean(0) - model.output_norm.normalize(s_next - obs)).square().sum(-1)
    torch.testing.assert_close(ICM()(pred, s_next), expected, rtol=1e-4, atol=1e-5)


def test_icm_rejects_missing_or_misshapen_next_obs():
    pred = Prediction(mean=torch.zeros(E, B, D), var=None, next_obs=torch.zeros(E, B, D))
    with pytest.raises(ValueError, match="next_obs"):
        ICM()(pred)
    with pytest.raises(ValueError, match="next_obs"):
        ICM()(pred, torch.zeros(B + 1, D))
    pred.scale = torch.ones(D + 1)
    with pytest.raises(ValueError, match="scale"):
        ICM()(pred, torch.zeros(B, D))


def test_icm_gradients_flow():
    next_obs = torch.randn(E, B, D, requires_grad=True)
    out = ICM()(Prediction(mean=next_obs, var=None, next_obs=next_obs, scale=torch.ones(D)), torch.zeros(B, D))
    (grad,) = torch.autograd.grad(out.sum(), next_obs)
    assert out.dtype == torch.float32 and torch.isfinite(grad).all() and grad.abs().sum() > 0


# ---- RND -------------------------------------------------------------------------------------
def small_rnd(**kwargs) -> RND:
    args = dict(obs_dim=4, hidden_sizes=(64, 64), out_dim=16, lr=1e-3,
                fit={"every": 2, "steps": 300, "batch_size": 64})
    args.update(kwargs)
    return RND(**args)


def test_rnd_declared_needs_and_defaults():
    assert not RND.needs_model and RND.needs_next_obs and not RND.needs_variance
    rnd = RND(obs_dim=3)
    assert rnd.fit_every == 1 and rnd.schedule.steps == 1 and rnd.schedule.batch_size == 256
    assert rnd.hidden_sizes == [256, 256] and rnd.out_dim == 64 and rnd.lr == 1e-4


def test_rnd_shape_and_defined_before_any_fit():
    torch.manual_seed(0)
    rnd = small_rnd()
    out = rnd(None, torch.randn(7, 4))
    assert out.shape == (7,) and out.dtype == torch.float32
    assert torch.isfinite(out).all() and (out > 0).all()
    assert not out.requires_grad  # no graph at call time
    with pytest.raises(ValueError, match="next_obs"):
        rnd(None, None)
    with pytest.raises(ValueError, match="next_obs"):
        rnd(None, torch.randn(7, 5))


def test_rnd_fit_lowers_reward_on_visited_states_not_on_far_ones_target_fixed():
    torch.manual_seed(0)
    rnd = small_rnd()
    visited = torch.randn(128, 4)
    far = torch.randn(128, 4) + 4.0  # ~4 std away from the visited states
    target_before = {k: v.clone() for k, v in rnd.target.state_dict().items()}
    predictor_before = [p.clone() for p in rnd.predictor.parameters()]
    before = rnd(None, visited).mean()

    info = rnd.fit(None, None, visited)

    assert set(info) == {"loss", "steps"} and info["steps"] == 300 and info["loss"] > 0
    after = rnd(None, visited).mean()
    assert after < before / 5
    assert rnd(None, far).mean() > 5 * after
    for k, v in rnd.target.state_dict().items():
        assert torch.equal(v, target_before[k]), k
    assert all(not p.requires_grad for p in rnd.target.parameters())
    assert any(not torch.equal(p, q) for p, q in zip(rnd.predictor.parameters(), predictor_before, strict=True))
    # the standardizer was refit on the visited next states
    torch.testing.assert_close(rnd.obs_norm.mean, visited.mean(0))


def test_rnd_deterministic_given_the_torch_seed():
    data = torch.randn(50, 4)
    runs = []
    for _ in range(2):
        torch.manual_seed(123)
        rnd = small_rnd(fit={"steps": 20, "batch_size": 16})
        info = rnd.fit(data, None, data)
        runs.append((info["loss"], rnd(None, data)))
    assert runs[0][0] == runs[1][0]
    assert torch.equal(runs[0][1], runs[1][1])


def test_rnd_from_scratch_resets_the_predictor_only():
    torch.manual_seed(0)
    rnd = small_rnd(fit={"steps": 5, "batch_size": 16, "from_scratch": True})
    target = [p.clone() for p in rnd.target.parameters()]
    data = torch.randn(40, 4)
    rnd.fit(None, None, data)
    rnd.fit(None, None, data)
    assert all(torch.equal(p, q) for p, q in zip(rnd.target.parameters(), target, strict=True))


def test_rnd_rejects_bad_arguments():
    with pytest.raises(ValueError, match="obs_dim"):
        RND(obs_dim=0)
    with pytest.raises(ValueError, match="activation"):
        RND(obs_dim=2, activation="gelu")
    with pytest.raises(ValueError, match="lr"):
        RND(obs_dim=2, lr=0.0)
    with pytest.raises(ValueError, match="unknown keys"):
        RND(obs_dim=2, fit={"evry": 3})


# ---- configs ---------------------------------------------------------------------------------
def test_reward_configs_build():
    icm = build(OmegaConf.load(CONF / "icm.yaml"))
    assert isinstance(icm, ICM)
    node = OmegaConf.load(CONF / "rnd.yaml")
    assert node.name == "rnd" and node._partial_
    rnd = build(node, obs_dim=5, device="cpu")
    assert isinstance(rnd, RND)
    assert rnd.hidden_sizes == [256, 256] and rnd.out_dim == 64 and rnd.lr == 1e-4
    assert (rnd.fit_every, rnd.schedule.steps, rnd.schedule.batch_size) == (1, 1, 256)
    assert rnd(None, torch.zeros(3, 5)).shape == (3,)


def test_the_rnd_bonus_adds_the_weighted_novelty_to_the_task_reward_and_refits_as_it_goes():
    import gymnasium as gym

    import hx.envs  # noqa: F401
    from hx.rewards.rnd import RND
    from hx.task_agents.rnd_bonus import RNDBonus

    torch.manual_seed(0)
    env = gym.make("hx/HalfCheetah-v0", max_episode_steps=50)
    rnd = RND(obs_dim=17, hidden_sizes=[32], out_dim=8, lr=1e-3, fit={"every": 1, "steps": 5, "batch_size": 16})
    wrapped = RNDBonus(env, rnd, bonus_scale=2.0)
    twin = gym.make("hx/HalfCheetah-v0", max_episode_steps=50)  # the same episode without the bonus
    wrapped.reset(seed=1)
    twin.reset(seed=1)
    bonuses = []
    for _ in range(40):
        action = np.full(6, 0.3, np.float32)
        obs, reward, *_, info = wrapped.step(action)
        _, task_reward, *_ = twin.step(action)
        assert reward == pytest.approx(task_reward + 2.0 * info["rnd_bonus"])
        assert info["rnd_bonus"] == pytest.approx(float(rnd(next_obs=torch.as_tensor(obs)[None])[0]))
        bonuses.append(info["rnd_bonus"])
    assert wrapped.steps == 40 and len(wrapped.visited) == 40
    assert np.mean(bonuses[-5:]) < np.mean(bonuses[:5])  # visited states become familiar
    with pytest.raises(ValueError, match="bonus_scale"):
        RNDBonus(env, rnd, bonus_scale=-1)
