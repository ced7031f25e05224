"""The exploration agent as MAX trains it (hx.sb3.explore_sac): what it reads, and how it learns."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
import toy
from gymnasium import spaces
from stable_baselines3 import SAC

from hx.core.params import ConfigError
from hx.models.ensemble import Ensemble
from hx.policies.sac_imagination import ImaginationSAC
from hx.rewards import Variance
from hx.sb3.explore_sac import AgentTerms, ExploreSAC, NormalizedStates, set_state_normalization, state_normalization
from hx.sb3.imagination_env import ImaginationVecEnv
from hx.sb3.sac_agent import SACSettings, make_sac, real_replay
from hx.sb3.warm_start import init_actor_from

OBS, ACT = toy.OBS, toy.ACT
SCALE, SHIFT = torch.tensor([5.0, 0.5, 2.0]), torch.tensor([3.0, -1.0, 10.0])  # far from N(0, 1) on purpose


def box(dim, bound=1.0):
    return spaces.Box(-bound, bound, (dim,), np.float32)


def shifted_model(n: int = 130):
    """An ensemble fit on ``n`` transitions whose states have mean SHIFT and std SCALE per dimension."""
    torch.manual_seed(0)
    model = Ensemble(obs_dim=OBS, act_dim=ACT, ensemble_size=3, hidden_sizes=[16],
                     fit={"every": 1, "steps": 5, "batch_size": 32})
    obs = torch.randn(n, OBS) * SCALE + SHIFT
    act = torch.rand(n, ACT) * 2 - 1
    next_obs = obs + 0.1 * torch.tanh(act @ torch.ones(ACT, OBS))
    model.fit(obs, act, next_obs)
    return model, obs, act, next_obs


def imagination_policy(model, **kwargs):
    settings = dict(sac={"batch_size": 16, "hidden_sizes": [16], "buffer_size": 4000},
                    n_actors=8, horizon=3, episodes=2, random_episodes=1, updates_per_episode=2,
                    real_updates=3, fresh_agent=False, seed=0)
    settings.update(kwargs)
    return ImaginationSAC(observation_space=box(OBS, 50.0), action_space=box(ACT), model=model, reward=Variance(),
                          **settings)


class Inputs:
    """Records what a module is called with (a forward pre-hook), as one (n, d) array."""

    def __init__(self, module: torch.nn.Module) -> None:
        self.seen: list[torch.Tensor] = []
        self.handle = module.register_forward_pre_hook(lambda _, args: self.seen.append(args[0].detach().clone()))

    def rows(self) -> torch.Tensor:
        return torch.cat(self.seen)


def test_the_agent_acts_on_states_normalized_with_the_models_statistics():
    model, obs, act, next_obs = shifted_model()
    policy = imagination_policy(model)
    policy.update(toy.buffer_of(obs, act, next_obs), obs[0].numpy())
    mean, std = model.state_statistics()
    torch.testing.assert_close(mean, obs.mean(0), rtol=1e-5, atol=1e-5)  # the model's own normalizer
    for extractor in (m for m in policy.agent.policy.modules() if isinstance(m, NormalizedStates)):
        torch.testing.assert_close(extractor.mean, mean)
        torch.testing.assert_close(extractor.std, std)
    first = policy.agent.actor.latent_pi[0]  # the actor's first Linear, right after the extractor
    seen = Inputs(first)
    state = obs[5].numpy()
    policy.act(state)
    torch.testing.assert_close(seen.rows()[0], (obs[5] - mean) / std, rtol=1e-5, atol=1e-5)
    assert seen.rows()[0].abs().max() < 5  # raw, the third coordinate alone is ~10


def test_the_agent_trains_on_normalized_replay_states_and_raw_ones_with_the_sb3_agent():
    model, obs, act, next_obs = shifted_model()
    buffer = toy.buffer_of(obs, act, next_obs)
    mean, std = model.state_statistics()
    original = ExploreSAC.train
    for terms, expected in ((AgentTerms.sb3(), obs), (AgentTerms(), (obs - mean) / std)):
        policy = imagination_policy(model, agent=terms, episodes=1, random_episodes=1)
        seen = {}

        def spy(self, gradient_steps, batch_size=64, _seen=seen):
            # the reactive updates: every state the critics read is a buffer state, normalized (the
            # features their extractor hands to the first layer; the batched critics have no qf0)
            rows = []
            hook = self.critic.features_extractor.register_forward_hook(lambda _m, _a, out: rows.append(out.detach()))
            try:
                original(self, gradient_steps, batch_size)
            finally:
                hook.remove()
            _seen.setdefault("rows", torch.cat(rows))

        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(ExploreSAC, "train", spy)
            policy.update(buffer, obs[0].numpy())
        rows = seen["rows"]
        distance = (rows[:, None, :] - expected[None]).abs().amax(-1).min(dim=1).values  # (n,)
        assert distance.max() < 1e-4, "the critic read a state that is not a (normalized) buffer state"


def test_every_real_transition_reaches_the_reactive_updates():
    model, obs, act, next_obs = shifted_model(n=130)  # 130 = one row of 128 actors + 2
    agent = make_sac(ImaginationVecEnv(box(OBS, 50.0), box(ACT), n_actors=128, horizon=2), SACSettings(
        batch_size=8, hidden_sizes=[8], buffer_size=1024), device="cpu")
    replay = real_replay(agent, obs.numpy(), act.numpy(), np.arange(130, dtype=np.float32), next_obs.numpy())
    assert replay.size() == 130
    np.testing.assert_allclose(replay.rewards[:130, 0], np.arange(130))
    np.testing.assert_allclose(replay.observations[129, 0], obs[129].numpy())  # the newest, kept
    batch = replay.sample(4000)
    assert set(batch.rewards.reshape(-1).long().tolist()) == set(range(130))  # every one sampled, none else

    sizes = {}

    def spy(self, gradient_steps, batch_size=64):
        sizes.setdefault("reactive", self.replay_buffer.size() * self.replay_buffer.n_envs)  # transitions

    for mode, expected in (("all", 130), ("whole_rows", 128)):
        sizes.clear()
        policy = imagination_policy(model, n_actors=128, real_transitions=mode)
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(ExploreSAC, "train", spy)
            policy.update(toy.buffer_of(obs, act, next_obs), obs[0].numpy())
        assert sizes["reactive"] == expected
        assert policy.agent.replay_buffer.n_envs == 128  # the imagination's own replay is back in place


def test_with_no_penalty_and_no_clipping_the_update_is_sb3s_and_each_term_changes_it():
    env = ImaginationVecEnv(box(OBS, 50.0), box(ACT), n_actors=4, horizon=2)
    _model, obs, act, next_obs = shifted_model()
    settings = SACSettings(batch_size=32, hidden_sizes=[16], buffer_size=512, learning_rate=3e-3)

    def trained(cls, **kw):
        torch.manual_seed(1)
        agent = make_sac(env, settings, device="cpu", cls=cls, **kw)
        agent.replay_buffer = real_replay(agent, obs.numpy(), act.numpy(), np.linspace(-1, 1, 130, dtype=np.float32),
                                          next_obs.numpy())
        np.random.seed(2)
        torch.manual_seed(3)
        agent.train(gradient_steps=6, batch_size=32)
        return torch.cat([p.detach().reshape(-1) for p in agent.policy.parameters()])

    sb3 = trained(SAC)
    torch.testing.assert_close(trained(ExploreSAC), sb3, rtol=0, atol=1e-5)  # tests/test_sac_update_equality.py
    maxs = trained(ExploreSAC, policy_penalty=1.0)
    assert not torch.equal(maxs, sb3)
    assert not torch.equal(trained(ExploreSAC, policy_penalty=1.0, penalty_form="pre_tanh"), maxs)
    assert not torch.equal(trained(ExploreSAC, grad_clip=1e-4), sb3)


def test_gradient_values_are_clipped_before_each_step():
    env = ImaginationVecEnv(box(OBS, 50.0), box(ACT), n_actors=4, horizon=2)
    _model, obs, act, next_obs = shifted_model()
    agent = make_sac(env, SACSettings(batch_size=32, hidden_sizes=[16], buffer_size=512), device="cpu",
                     cls=ExploreSAC, grad_clip=0.01)
    agent.replay_buffer = real_replay(agent, obs.numpy(), act.numpy(), 100 * np.ones(130, np.float32), next_obs.numpy())
    largest = []
    for optimizer in (agent.actor.optimizer, agent.critic.optimizer):
        step = optimizer.step

        def spied(*a, _step=step, _opt=optimizer, **k):
            largest.append(max(p.grad.abs().max().item() for g in _opt.param_groups for p in g["params"]
                               if p.grad is not None))
            return _step(*a, **k)

        optimizer.step = spied
    agent.train(gradient_steps=3, batch_size=32)
    assert len(largest) == 6 and max(largest) <= 0.01 + 1e-9


def test_the_normalization_travels_with_a_checkpoint_and_the_transfer():
    model, obs, act, next_obs = shifted_model()
    policy = imagination_policy(model)
    policy.update(toy.buffer_of(obs, act, next_obs), obs[0].numpy())
    states = obs[:6].numpy()
    before = np.stack([policy.act(s) for s in states])
    restored = imagination_policy(copy.deepcopy(model))
    restored.set_state(policy.get_state())
    np.testing.assert_array_equal(np.stack([restored.act(s) for s in states]), before)
    assert state_normalization(restored.agent) is not None

    task = make_sac(ImaginationVecEnv(box(OBS, 50.0), box(ACT), n_actors=1, horizon=2),
                    SACSettings(hidden_sizes=[16], buffer_size=64), device="cpu", normalized_states=True)
    init_actor_from(task, policy.agent)
    set_state_normalization(task, *state_normalization(policy.agent))
    np.testing.assert_allclose(task.predict(states, deterministic=True)[0], before, atol=1e-6)
    critic_stats = task.critic.features_extractor.mean
    torch.testing.assert_close(critic_stats, model.state_statistics()[0])
    raw_task = make_sac(ImaginationVecEnv(box(OBS, 50.0), box(ACT), n_actors=1, horizon=2),
                        SACSettings(hidden_sizes=[16], buffer_size=64), device="cpu")
    with pytest.raises(ValueError, match="architectures"):
        init_actor_from(raw_task, policy.agent)


def test_agent_terms_check_their_values_and_a_model_free_agent_cannot_normalize():
    with pytest.raises(ConfigError, match=r"policy\.agent\.grad_clip=-1"):
        AgentTerms(grad_clip=-1)
    with pytest.raises(ConfigError, match=r"policy\.agent\.policy_penalty"):
        AgentTerms(policy_penalty="big")
    with pytest.raises(ValueError, match="unknown keys"):
        AgentTerms.create({"normalise_states": True})
    assert AgentTerms.create(None) == AgentTerms(normalize_states=True, policy_penalty=1e-3, penalty_form="max",
                                                 grad_clip=5.0)  # MAX's
