"""policy=disagreement_diff: gradient ascent of the ensemble variance at (s, pi(s)) through frozen models."""
from __future__ import annotations

import numpy as np
import pytest
import torch
import toy
from gymnasium import spaces

from hx.cli.validation import validate
from hx.policies.disagreement_diff import DifferentiableDisagreement
from hx.rewards import Variance

OBS, ACT = toy.OBS, toy.ACT
SAC = {"hidden_sizes": [32, 32], "learning_rate": 1e-3, "batch_size": 64, "buffer_size": 100}
# The toy's deltas are ~0.1 in env units, so its next-state variance is ~100x below the entropy
# bonus these tests weigh it against; in the model's normalized output space it is of order 1.
REWARD = Variance(space="output")


def fitted(members=4, seed=0):
    model, obs, act, next_obs = toy.fitted(members=members, seed=seed)
    return model, toy.buffer_of(obs, act, next_obs)


def box(dim, low=-1.0, high=1.0):
    return spaces.Box(low, high, (dim,), np.float32)


def policy_for(model, action_space=None, **kwargs):
    args = {"updates": 30, "batch_size": 64, "seed": 0, **kwargs}
    return DifferentiableDisagreement(observation_space=box(OBS), action_space=action_space or box(ACT),
                                      model=model, reward=REWARD, sac=SAC, **args)


def mean_reward(policy, models, obs):
    """The variance reward of the actor's (deterministic) actions at ``obs``, averaged."""
    with torch.no_grad():
        squashed = policy.agent.actor(obs, deterministic=True)  # (B, a) in [-1, 1]
        return float(policy.reward(models.predict(obs, policy._to_env_actions(squashed))).mean())


def best_reward(models, obs, n=21):
    """The per-state maximum of the variance reward over an n x n grid of actions, averaged."""
    g = torch.linspace(-1, 1, n)
    grid = torch.cartesian_prod(g, g)  # (n^2, 2)
    with torch.no_grad():
        pred = models.predict(obs.repeat_interleave(len(grid), 0), grid.repeat(len(obs), 1))
        return float(REWARD(pred).reshape(len(obs), len(grid)).max(dim=1).values.mean())


def test_updates_raise_the_variance_of_the_actors_actions_and_leave_the_model_frozen():
    model, buffer = fitted()
    policy = policy_for(model, updates=100)
    obs = buffer.tensors()[0]
    models = model.sample()
    best = best_reward(models, obs)
    model_before = {k: v.clone() for k, v in model.state_dict().items()}
    grads_before = [None if p.grad is None else p.grad.clone() for p in model.parameters()]  # from its fit
    actor_before = {k: v.clone() for k, v in policy.agent.actor.state_dict().items()}
    before = mean_reward(policy, models, obs)
    stats = policy.update(buffer)
    after = mean_reward(policy, models, obs)
    print(f"variance reward of the actor's actions on the 200 training states: {before:.4g} -> {after:.4g} "
          f"(best action of a 21 x 21 grid per state: {best:.4g})")
    assert after - before > 0.5 * (best - before)  # more than half the way to the per-state optimum
    assert set(stats) == {"diff_reward"} and np.isfinite(stats["diff_reward"]) and stats["diff_reward"] > 0
    for key, value in model.state_dict().items():  # frozen: no step, no gradient reached the model
        torch.testing.assert_close(value, model_before[key], rtol=0, atol=0)
    for p, g in zip(model.parameters(), grads_before, strict=True):
        assert (p.grad is None) == (g is None) and (g is None or torch.equal(p.grad, g))
    changed = [k for k, v in policy.agent.actor.state_dict().items() if not torch.equal(v, actor_before[k])]
    assert changed  # the actor did move


def test_act_is_random_before_the_first_update_then_the_actors_and_in_the_action_space():
    model, buffer = fitted()
    space = box(ACT, low=-2.0, high=0.5)  # not [-1, 1]: actions are rescaled
    policy = policy_for(model, action_space=space, updates=2)
    obs = buffer.tensors()[0][0].numpy()
    assert policy.save("unused") is None  # nothing trained, nothing saved
    assert space.contains(policy.act(obs))
    policy.update(buffer)
    actions = np.stack([policy.act(obs) for _ in range(20)])
    assert actions.shape == (20, ACT) and all(space.contains(a) for a in actions)
    assert len({tuple(a) for a in actions}) > 1  # stochastic
    squashed, _ = policy.agent.actor.action_log_prob(torch.as_tensor(obs)[None])
    scaled = policy._to_env_actions(squashed)
    assert ((scaled >= -2.0) & (scaled <= 0.5)).all()


def test_a_longer_horizon_rolls_through_the_models_and_gives_finite_stats():
    model, buffer = fitted()
    policy = policy_for(model, updates=3, horizon=2)
    rewards, log_probs, total = policy.objective(model.sample(), buffer.tensors()[0][:10])
    assert rewards.shape == log_probs.shape == (2, 10) and total.shape == (10,)
    total.mean().backward()  # differentiable along the trajectory, into the actor only
    assert any(p.grad is not None for p in policy.agent.actor.parameters())
    stats = policy.update(buffer)
    assert np.isfinite(stats["diff_reward"])


def test_the_saved_actor_loads_in_sb3(tmp_path):
    from stable_baselines3 import SAC as SB3SAC

    model, buffer = fitted()
    policy = policy_for(model, updates=2)
    policy.update(buffer)
    saved = policy.save(tmp_path / "policy")
    agent = SB3SAC.load(saved, device="cpu")
    obs = buffer.tensors()[0][:4].numpy()
    torch.testing.assert_close(agent.actor(torch.as_tensor(obs), deterministic=True),
                               policy.agent.actor(torch.as_tensor(obs), deterministic=True))


@pytest.mark.parametrize("key,value", [("updates", 0), ("batch_size", -1), ("horizon", 1.5),
                                       ("entropy_coef", -0.1), ("updates", True)])
def test_bad_arguments_name_the_key(key, value):
    model, _ = fitted(members=2)
    with pytest.raises(ValueError, match=f"policy.{key}"):
        policy_for(model, **{key: value})


def test_it_needs_a_model_and_a_reward_of_the_predictions():
    model, _ = fitted(members=2)
    with pytest.raises(ValueError, match="disagreement_diff"):
        DifferentiableDisagreement(observation_space=box(OBS), action_space=box(ACT), model=None,
                                   reward=REWARD, sac=SAC)

    class NeedsNext(Variance):
        needs_next_obs = True

    with pytest.raises(ValueError, match="next state"):
        DifferentiableDisagreement(observation_space=box(OBS), action_space=box(ACT), model=model,
                                   reward=NeedsNext(), sac=SAC)


def test_the_method_preset_picks_ensemble_variance_and_the_policy(compose_cfg):
    cfg = compose_cfg(["env=acrobot", "method=disagreement_diff"])
    validate(cfg)
    assert (cfg.model.name, cfg.reward.name, cfg.policy.name, cfg.method.name) == \
        ("ensemble", "variance", "disagreement_diff", "disagreement_diff")
    p = cfg.policy
    assert (p.updates, p.batch_size, p.horizon, p.entropy_coef) == (100, 256, 1, 1e-3)
    assert list(p.sac.hidden_sizes) == [256, 256]  # Table 1's actor, transferable


def test_the_aligned_ablation_trains_at_the_current_state_and_acts_with_the_mean():
    model, buffer = fitted()
    here = buffer.tensors()[0][7].numpy()  # (d,) the real state the actor acts from next
    policy = policy_for(model, updates=40, start="current", deterministic=True)
    models = model.sample()
    before_here = mean_reward(policy, models, torch.as_tensor(here)[None])
    policy.update(buffer, here)
    assert mean_reward(policy, models, torch.as_tensor(here)[None]) > before_here  # ascended at that state
    first, second = policy.act(here), policy.act(here)
    np.testing.assert_array_equal(first, second)  # the mean action: no sampling
    sampled = policy_for(model, updates=1)
    sampled.update(buffer, here)
    assert not np.array_equal(sampled.act(here), sampled.act(here))  # the default samples
    with pytest.raises(ValueError, match="start=current needs the current real state"):
        policy.update(buffer, None)


def test_the_small_scale_gives_the_actor_the_sac_methods_share_of_its_paper_budget(compose_cfg):
    small = compose_cfg(["env=acrobot", "method=disagreement_diff", "scale=small"]).policy
    paper = compose_cfg(["env=acrobot", "method=disagreement_diff", "scale=paper"]).policy
    sac_small = compose_cfg(["env=acrobot", "method=ours", "scale=small"])
    sac_paper = compose_cfg(["env=acrobot", "method=ours", "scale=paper"])

    def per_retraining(cfg):
        p = cfg.policy  # a fresh agent's first random_episodes act at random, so they train nothing
        trained = p.episodes - (p.random_episodes if p.fresh_agent else 0)
        return p.real_updates + trained * p.updates_per_episode

    refits_small = 10_000 // sac_small.model.fit.every
    refits_paper = 10_000 // sac_paper.model.fit.every
    sac_share = per_retraining(sac_small) * refits_small / (per_retraining(sac_paper) * refits_paper)
    diff_share = small.updates * refits_small / (paper.updates * refits_paper)
    assert diff_share == pytest.approx(sac_share, rel=0.05)
    assert small.batch_size == paper.batch_size
