"""hx's SB3 glue: the model-backed VecEnv, the intrinsic-reward wrapper, SAC from the paper's settings."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
import toy
from gymnasium import spaces

from hx.core.buffer import TransitionBuffer
from hx.models.ensemble import Ensemble
from hx.models.max_ensemble import MaxEnsemble
from hx.policies.sac_imagination import ImaginationSAC
from hx.rewards import JRD, Variance
from hx.sb3.imagination_env import ImaginationVecEnv
from hx.sb3.reward_wrapper import IntrinsicRewardWrapper
from hx.sb3.sac_agent import SACSettings, add_transitions, make_sac

OBS, ACT = toy.OBS, toy.ACT


fitted = toy.fitted


def box(dim):
    return spaces.Box(-1.0, 1.0, (dim,), np.float32)


@pytest.mark.parametrize("cls,reward", [(Ensemble, Variance()), (MaxEnsemble, JRD())])
def test_batched_imagined_step_matches_one_actor_at_a_time(cls, reward):
    model, obs, _, _ = fitted(cls)
    models = model.sample()
    venv = ImaginationVecEnv(box(OBS), box(ACT), n_actors=6, horizon=4, next_state="mean", seed=1)
    venv.set_models(models, reward, obs)
    state = torch.as_tensor(venv.reset())
    action = torch.rand(6, ACT) * 2 - 1
    followed = torch.tensor([0, 1, 2, 3, 0, 2])
    next_state, r = venv.imagine(state, action, followed)
    for i in range(6):
        pred_i = models.predict(state[i:i + 1], action[i:i + 1])  # all members at actor i alone
        expected_next = pred_i.next_obs[followed[i], 0]
        torch.testing.assert_close(next_state[i], expected_next, rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(r[i], reward(pred_i, expected_next[None])[0], rtol=1e-5, atol=1e-6)
    assert (r > 0).all()


def test_vecenv_starts_at_real_states_and_truncates_at_the_horizon():
    model, obs, _, _ = fitted()
    venv = ImaginationVecEnv(box(OBS), box(ACT), n_actors=5, horizon=3, reward_scale=2.0, seed=0)
    venv.set_models(model.sample(), Variance(), obs)
    start = venv.reset()
    assert start.shape == (5, OBS) and start.dtype == np.float32
    real = obs.numpy()
    assert all(np.isclose(real, row, atol=1e-6).all(axis=1).any() for row in start)
    seen = []
    for t in range(3):
        out, rewards, dones, infos = venv.step(np.zeros((5, ACT), np.float32))
        seen.append(rewards)
        assert rewards.shape == (5,) and (rewards > 0).all()
        assert dones.all() == (t == 2)
    assert all(info["TimeLimit.truncated"] and info["terminal_observation"].shape == (OBS,) for info in infos)
    assert all(np.isclose(real, row, atol=1e-6).all(axis=1).any() for row in out)  # reset to real states
    # SB3 sees the scaled reward; mean_reward reports the unscaled one.
    assert venv.mean_reward() == pytest.approx(float(np.mean(seen)) / 2, rel=1e-5)


class ToyEnv(gym.Env):
    """s' = s + 0.1 a, reward = s'[0]: known dynamics for the wrapper test."""

    observation_space = box(OBS)
    action_space = box(ACT)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = self.np_random.uniform(-0.5, 0.5, OBS).astype(np.float32)
        return self.s.copy(), {}

    def step(self, action):
        self.s = (self.s + 0.1 * np.resize(action, OBS)).astype(np.float32)
        return self.s.copy(), float(self.s[0]), False, False, {}


def test_reward_wrapper_returns_the_models_intrinsic_reward_for_the_same_transition():
    model, *_ = fitted()
    env = IntrinsicRewardWrapper(ToyEnv(), Variance(), model, reward_scale=3.0)
    obs, _ = env.reset(seed=0)
    action = np.array([0.5, -0.2], np.float32)
    next_obs, reward, _, _, info = env.step(action)
    with torch.no_grad():
        pred = model.sample().predict(torch.as_tensor(obs)[None], torch.as_tensor(action)[None])
        expected = 3.0 * float(Variance()(pred)[0])
    assert reward == pytest.approx(expected, rel=1e-5)
    assert info["task_reward"] == pytest.approx(float(next_obs[0]))


def test_sac_built_from_the_papers_settings():
    settings = SACSettings.create({"name": "exp", "learning_rate": 1e-3, "batch_size": 4096, "alpha": 0.02,
                                   "hidden_sizes": [64, 64], "gamma": 0.99, "tau": 5e-3, "reward_scale": 1.0,
                                   "buffer_size": 1000})
    agent = make_sac(ToyEnv(), settings, device="cpu")
    assert agent.learning_rate == 1e-3 and agent.batch_size == 4096
    assert float(agent.ent_coef_tensor) == pytest.approx(0.02)
    assert agent.gamma == 0.99 and agent.tau == 5e-3
    assert [m.out_features for m in agent.actor.latent_pi if isinstance(m, torch.nn.Linear)] == [64, 64]
    with pytest.raises(ValueError, match="unknown keys"):
        SACSettings.create({"lr": 1e-3})


def test_real_transitions_enter_the_agents_buffer_in_rows_of_n_envs():
    venv = ImaginationVecEnv(box(OBS), box(ACT), n_actors=4, horizon=3)
    agent = make_sac(venv, SACSettings(batch_size=8, buffer_size=100, hidden_sizes=[8]), device="cpu")
    obs, act = np.random.randn(10, OBS).astype(np.float32), np.random.uniform(-1, 1, (10, ACT)).astype(np.float32)
    added = add_transitions(agent, obs, act, np.arange(10, dtype=np.float32), obs + 1)
    assert added == 8 and agent.replay_buffer.pos == 2
    np.testing.assert_allclose(agent.replay_buffer.rewards[:2].reshape(-1), np.arange(8))
    np.testing.assert_allclose(agent.replay_buffer.actions[:2].reshape(-1, ACT), act[:8], atol=1e-6)


def test_imagination_policy_update_trains_an_agent_that_acts_in_the_real_action_space():
    model, obs, act, next_obs = fitted()
    buffer = TransitionBuffer(OBS, ACT, capacity=256)
    for row in zip(obs, act, next_obs, strict=True):
        buffer.add(*row)
    policy = ImaginationSAC(observation_space=box(OBS), action_space=box(ACT), model=model, reward=Variance(),
                            sac={"batch_size": 16, "hidden_sizes": [16], "buffer_size": 2000},
                            n_actors=4, horizon=5, episodes=2, random_episodes=1, updates_per_episode=3,
                            real_updates=4, fresh_agent=False)
    assert policy.act(obs[0].numpy()).shape == (ACT,)  # random before the first update
    stats = policy.update(buffer, obs[0].numpy())
    first = policy.agent
    assert stats["imagined_reward"] > 0 and stats["real_reward"] > 0
    assert first._n_updates == 4 + 3  # real updates, then updates after the one learning episode
    policy.update(buffer, obs[1].numpy())
    assert policy.agent is first and first._n_updates == 7 + 4 + 2 * 3  # kept: no random episode now
    action = policy.act(obs[0].numpy())
    assert action.shape == (ACT,) and np.all(np.abs(action) <= 1)


def small_policy(model, **kwargs) -> ImaginationSAC:
    args = dict(sac={"batch_size": 16, "hidden_sizes": [16], "buffer_size": 2000}, n_actors=6, horizon=4,
                episodes=2, random_episodes=1, updates_per_episode=2, real_updates=3)
    return ImaginationSAC(observation_space=box(OBS), action_space=box(ACT), model=model, reward=Variance(),
                          **{**args, **kwargs})


def test_every_imagined_actor_starts_at_the_given_real_state(monkeypatch):
    """MAX's update_init_state: with start=current all actors of every imagined episode start at
    the real state the agent acts from next, never at other buffer states."""
    model, obs, act, next_obs = fitted()
    policy = small_policy(model)
    resets = []
    real_reset = ImaginationVecEnv.reset

    def spy(self):
        out = real_reset(self)
        resets.append(out.copy())
        return out

    monkeypatch.setattr(ImaginationVecEnv, "reset", spy)
    here = (obs[3] + 0.25).numpy()  # a state that is in no row of the buffer
    policy.update(toy.buffer_of(obs, act, next_obs), here)
    assert len(resets) >= 2  # one reset per imagined episode
    for start in resets:
        np.testing.assert_allclose(start, np.broadcast_to(here, start.shape), atol=1e-6)
    # start=buffer draws the actors from the buffer's states instead
    resets.clear()
    small_policy(model, start="buffer").update(toy.buffer_of(obs, act, next_obs), here)
    real = obs.numpy()
    assert all(np.isclose(real, row, atol=1e-6).all(axis=1).any() for start in resets for row in start)


def test_the_replay_holds_no_real_transition_when_imagined_training_starts(monkeypatch):
    """MAX's agent.reset_replay(): the 100 reactive updates use the relabelled real buffer, then the
    replay is emptied, so that imagined training sees imagined data only."""
    model, obs, act, next_obs = fitted()
    seen = {}

    def record(policy):
        def learn(*args, **kwargs):
            rb = policy.agent.replay_buffer
            seen["size"] = rb.size()
            seen["updates"] = policy.agent._n_updates
            return real_learn(*args, **kwargs)
        return learn

    for reset, expected in ((True, 0), (False, None)):
        policy = small_policy(model, reset_replay=reset)
        policy.agent = policy._new_agent()
        real_learn = policy.agent.learn
        policy.fresh_agent = False  # keep the agent whose learn is spied on
        monkeypatch.setattr(policy.agent, "learn", record(policy))
        policy.update(toy.buffer_of(obs, act, next_obs), obs[0].numpy())
        assert seen["updates"] == 3  # the real updates ran before imagination
        if expected is None:
            assert seen["size"] > 0  # the real transitions stayed in
        else:
            assert seen["size"] == expected


def test_the_real_env_is_stepped_with_the_deterministic_action():
    model, obs, act, next_obs = fitted()
    policy = small_policy(model)
    policy.update(toy.buffer_of(obs, act, next_obs), obs[0].numpy())
    state = obs[2].numpy()
    first = policy.act(state)
    assert all(np.array_equal(first, policy.act(state)) for _ in range(5))
    expected, _ = policy.agent.predict(state, deterministic=True)
    np.testing.assert_array_equal(first, expected)
    policy.deterministic = False
    assert not all(np.array_equal(first, policy.act(state)) for _ in range(5))


def test_resample_step_draws_new_models_at_every_imagined_step():
    from hx.models.generator import Generator

    gen = Generator(obs_dim=OBS, act_dim=ACT, ensemble_size=3, hidden_sizes=[8], z_dim=4, generator_hidden=[8])
    venv = ImaginationVecEnv(box(OBS), box(ACT), n_actors=2, horizon=3, seed=0)
    _, obs, _, _ = fitted()
    for resample, distinct in ((gen.sample, 3), (None, 1)):
        venv.set_models(gen.sample(), Variance(), obs, resample=resample)
        venv.reset()
        weights = []
        for _ in range(3):
            venv.step(np.zeros((2, ACT), np.float32))
            weights.append(venv.models.weights[0][0].clone())
        pairs = {(i, j) for i in range(3) for j in range(i) if not torch.equal(weights[i], weights[j])}
        assert len(pairs) == (3 if distinct == 3 else 0)  # every pair of steps differs, or none does


def test_a_gaussian_models_imagined_next_state_is_drawn_from_the_followed_member():
    """MAX's Imagination.step: s' ~ N(mean_j, var_j) of the followed member j, in env units."""
    model, obs, _, _ = fitted(MaxEnsemble)
    models = model.sample()
    n = 4000
    venv = ImaginationVecEnv(box(OBS), box(ACT), n_actors=n, horizon=2, seed=0)
    venv.set_models(models, JRD(), obs)
    state = obs[:1].expand(n, OBS)
    action = torch.zeros(n, ACT)
    followed = torch.full((n,), 2)
    drawn, _ = venv.imagine(state, action, followed)  # (n, d)
    pred = models.predict(obs[:1], action[:1])
    mean = pred.next_obs[2, 0]
    std = pred.var[2, 0].sqrt() * pred.scale
    torch.testing.assert_close(drawn.mean(0), mean, atol=4 * float(std.max()) / n ** 0.5, rtol=0)
    torch.testing.assert_close(drawn.std(0), std, rtol=0.06, atol=0)
    by_mean = ImaginationVecEnv(box(OBS), box(ACT), n_actors=n, horizon=2, next_state="mean")
    by_mean.set_models(models, JRD(), obs)
    deterministic, _ = by_mean.imagine(state, action, followed)
    torch.testing.assert_close(deterministic, mean.expand(n, OBS))


def test_nonfinite_imagined_transitions_are_counted_and_replaced():
    model, obs, _, _ = fitted()
    venv = ImaginationVecEnv(box(OBS), box(ACT), n_actors=4, horizon=3, seed=0)
    venv.set_models(model.sample(), Variance(), obs)
    venv.reset()

    def broken(state, action, followed):
        next_state, reward = state + 0.1, torch.ones(state.shape[0])
        next_state[0, 1], reward[2] = float("inf"), float("nan")
        return next_state, reward

    venv.imagine = broken
    out, rewards, _, _ = venv.step(np.zeros((4, ACT), np.float32))
    assert np.isfinite(out).all() and np.isfinite(rewards).all()
    assert venv.nonfinite_fraction() == 0.5  # rows 0 and 2 of 4
    venv.set_models(model.sample(), Variance(), obs)
    assert venv.nonfinite_fraction() == 0.0


def test_follow_mean_steps_every_actor_to_the_models_mean():
    model, obs, _, _ = fitted()
    models = model.sample()
    venv = ImaginationVecEnv(box(OBS), box(ACT), n_actors=3, horizon=2, follow="mean", seed=0)
    venv.set_models(models, Variance(), obs)
    state = torch.as_tensor(venv.reset())
    action = torch.rand(3, ACT) * 2 - 1
    next_state, reward = venv.imagine(state, action, torch.tensor([0, 1, 2]))
    pred = models.predict(state, action)
    torch.testing.assert_close(next_state, pred.next_obs.mean(0))
    torch.testing.assert_close(reward, Variance()(pred, next_state))
    assert (reward > 0).all()  # hx's variance is across the models, not of the repeated mean
    with pytest.raises(ValueError, match=r"policy.follow"):
        ImaginationVecEnv(box(OBS), box(ACT), n_actors=3, horizon=2, follow="best")
