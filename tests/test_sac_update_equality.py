"""The exploration agent's update (hx.sb3.explore_sac) computes what SB3's ``SAC.train`` computes
(plus MAX's two terms), with SB3's separate critics and with hx's batched ones; and the batched agent
saves and loads as an SB3 model."""
from __future__ import annotations

import copy

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.policies import ContinuousCritic

from hx.core.adam import EagerAdam
from hx.sb3.batched_critic import BatchedCritic, BatchedCriticPolicy
from hx.sb3.eager_sac import EagerSAC
from hx.sb3.explore_sac import AgentTerms, ExploreSAC
from hx.sb3.imagination_env import ImaginationVecEnv
from hx.sb3.sac_agent import SACSettings, make_sac, real_replay, save_agent
from hx.sb3.sac_state import agent_state, load_agent_state

OBS, ACT, N = 4, 2, 160
ATOL = 1e-5


def box(dim, bound=1.0):
    return spaces.Box(-bound, bound, (dim,), np.float32)


def replay_arrays():
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((N, OBS)).astype(np.float32)
    act = rng.uniform(-1, 1, (N, ACT)).astype(np.float32)
    next_obs = (obs + 0.1 * rng.standard_normal((N, OBS))).astype(np.float32)
    return obs, act, rng.standard_normal(N).astype(np.float32), next_obs


def built(cls, alpha=0.02, **kwargs) -> SAC:
    """An agent on a replay of N random transitions; the same weights for every ``cls`` (seed 1)."""
    env = ImaginationVecEnv(box(OBS, 50.0), box(ACT), n_actors=4, horizon=2)
    settings = SACSettings(batch_size=32, hidden_sizes=[16, 16], buffer_size=512, learning_rate=3e-3, alpha=alpha)
    torch.manual_seed(1)
    agent = make_sac(env, settings, device="cpu", cls=cls, **kwargs)
    agent.replay_buffer = real_replay(agent, *replay_arrays())
    return agent


def stacked(critic: ContinuousCritic) -> list[torch.Tensor]:
    """Every critic's layers as (n, in, out) weights and (n, 1, out) biases, of either kind of critic."""
    if isinstance(critic, BatchedCritic):
        return [p.detach() for p in (*critic.weights, *critic.biases)]
    linears = [[m for m in q if isinstance(m, torch.nn.Linear)] for q in critic.q_networks]
    weights = [torch.stack([q[k].weight.detach().T for q in linears]) for k in range(len(linears[0]))]
    biases = [torch.stack([q[k].bias.detach()[None] for q in linears]) for k in range(len(linears[0]))]
    return weights + biases


def everything(agent: SAC) -> torch.Tensor:
    """The actor, critics, target critics (stacked) and the log temperature, as one vector."""
    parts = [p.detach() for p in agent.actor.parameters()] + stacked(agent.critic) + stacked(agent.critic_target)
    if agent.log_ent_coef is not None:
        parts.append(agent.log_ent_coef.detach())
    return torch.cat([p.reshape(-1) for p in parts])


def reference_train(agent: SAC, gradient_steps: int, batch_size: int, penalty: float, clip: float | None) -> None:
    """SB3 2.9's ``SAC.train`` loop, statement for statement (its logging left out), plus MAX's two
    terms where marked: the penalty on ``tanh(mu)`` and on MAX's tanh-rescaled raw log-std, and
    gradient values clipped before each optimizer step."""
    agent.policy.set_training_mode(True)
    for gradient_step in range(gradient_steps):
        replay_data = agent.replay_buffer.sample(batch_size)
        actions_pi, log_prob = agent.actor.action_log_prob(replay_data.observations)
        log_prob = log_prob.reshape(-1, 1)
        if agent.ent_coef_optimizer is not None:
            ent_coef = torch.exp(agent.log_ent_coef.detach())
            ent_coef_loss = -(agent.log_ent_coef * (log_prob + agent.target_entropy).detach()).mean()
            agent.ent_coef_optimizer.zero_grad()
            ent_coef_loss.backward()
            agent.ent_coef_optimizer.step()
        else:
            ent_coef = agent.ent_coef_tensor
        with torch.no_grad():
            next_actions, next_log_prob = agent.actor.action_log_prob(replay_data.next_observations)
            next_q_values = torch.cat(agent.critic_target(replay_data.next_observations, next_actions), dim=1)
            next_q_values, _ = torch.min(next_q_values, dim=1, keepdim=True)
            next_q_values = next_q_values - ent_coef * next_log_prob.reshape(-1, 1)
            target_q_values = replay_data.rewards + (1 - replay_data.dones) * agent.gamma * next_q_values
        current_q_values = agent.critic(replay_data.observations, replay_data.actions)
        critic_loss = 0.5 * sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
        agent.critic.optimizer.zero_grad()
        critic_loss.backward()
        if clip is not None:  # MAX's clipping
            torch.nn.utils.clip_grad_value_(agent.critic.parameters(), clip)
        agent.critic.optimizer.step()
        q_values_pi = torch.cat(agent.critic(replay_data.observations, actions_pi), dim=1)
        min_qf_pi, _ = torch.min(q_values_pi, dim=1, keepdim=True)
        actor_loss = (ent_coef * log_prob - min_qf_pi).mean()
        if penalty > 0:  # MAX's penalty, as MAX's sac.py computes it from the actor's raw outputs
            latent = agent.actor.latent_pi(agent.actor.extract_features(replay_data.observations,
                                                                        agent.actor.features_extractor))
            mu, raw_log_std = agent.actor.mu(latent), agent.actor.log_std(latent)
            max_log_std = -20 + 0.5 * (2 - (-20)) * (torch.tanh(raw_log_std) + 1)  # LOG_STD_MIN, LOG_STD_MAX = -20, 2
            actor_loss = actor_loss + penalty * torch.tanh(mu).pow(2).mean() + penalty * max_log_std.pow(2).mean()
        agent.actor.optimizer.zero_grad()
        actor_loss.backward()
        if clip is not None:  # MAX's clipping
            torch.nn.utils.clip_grad_value_(agent.actor.parameters(), clip)
        agent.actor.optimizer.step()
        if gradient_step % agent.target_update_interval == 0:
            for param, target_param in zip(agent.critic.parameters(), agent.critic_target.parameters(), strict=True):
                target_param.data.mul_(1 - agent.tau)
                torch.add(target_param.data, param.data, alpha=agent.tau, out=target_param.data)


def after(agent: SAC, steps: int, train=None) -> torch.Tensor:
    np.random.seed(2)  # the replay's draws
    torch.manual_seed(3)  # the actor's
    (train or agent.train)(gradient_steps=steps, batch_size=32)
    return everything(agent)


@pytest.mark.parametrize("alpha", [0.02, "auto"])
@pytest.mark.parametrize("batched", [False, True])
@pytest.mark.parametrize("steps", [1, 8])
def test_with_no_penalty_and_no_clipping_the_update_is_sb3s_own(alpha, batched, steps):
    sb3 = after(built(SAC, alpha), steps)
    agent = built(ExploreSAC, alpha, batched_critics=batched)
    assert isinstance(agent.critic, BatchedCritic) == batched
    before = everything(agent)
    torch.testing.assert_close(before, everything(built(SAC, alpha)), rtol=0, atol=0)  # the same weights to start
    mine = after(agent, steps)
    assert (mine - before).abs().max() > 1e-3  # it learned something
    torch.testing.assert_close(mine, sb3, rtol=0, atol=ATOL)


@pytest.mark.parametrize("alpha", [0.02, "auto"])
@pytest.mark.parametrize("batched", [False, True])
def test_with_maxs_penalty_and_clipping_the_update_is_sb3s_plus_the_two_terms(alpha, batched):
    penalty, clip = 0.5, 0.05  # large enough to move the weights visibly
    reference = built(SAC, alpha)
    expected = after(reference, 8, lambda **kw: reference_train(reference, penalty=penalty, clip=clip, **kw))
    mine = after(built(ExploreSAC, alpha, policy_penalty=penalty, grad_clip=clip, batched_critics=batched), 8)
    torch.testing.assert_close(mine, expected, rtol=0, atol=ATOL)
    plain = after(built(SAC, alpha), 8)
    assert (mine - plain).abs().max() > 1e-3  # the terms matter at these weights
    pre_tanh = after(built(ExploreSAC, alpha, policy_penalty=penalty, grad_clip=clip, batched_critics=batched,
                           penalty_form="pre_tanh"), 8)
    assert (pre_tanh - mine).abs().max() > 1e-4  # and the form does


def test_the_batched_critic_is_sb3s_critics_in_its_values_and_draws_its_weights_as_sb3_does():
    torch.manual_seed(5)
    separate = built(ExploreSAC).critic
    batched = built(ExploreSAC, batched_critics=True).critic
    torch.testing.assert_close(torch.cat([t.reshape(-1) for t in stacked(batched)]),
                               torch.cat([t.reshape(-1) for t in stacked(separate)]), rtol=0, atol=0)
    obs, act = torch.randn(9, OBS), torch.rand(9, ACT) * 2 - 1
    for mine, theirs in zip(batched(obs, act), separate(obs, act), strict=True):
        assert mine.shape == (9, 1)
        torch.testing.assert_close(mine, theirs, rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(batched.q1_forward(obs, act), separate.q1_forward(obs, act), rtol=1e-6, atol=1e-6)
    actions = act.clone().requires_grad_(True)
    batched.q_values(obs, actions, frozen=True).sum().backward()
    assert actions.grad is not None and all(p.grad is None for p in batched.parameters())
    with pytest.raises(ValueError, match="activation_fn=GELU"):
        BatchedCritic(box(OBS), box(ACT), [8], batched.features_extractor, OBS, activation_fn=torch.nn.GELU)


def test_the_option_picks_the_critics_and_the_terms_build_batched_ones_by_default():
    assert AgentTerms.create(None).batched_critics is True
    kwargs = AgentTerms.create({"batched_critics": False}).sac_kwargs()
    assert type(built(**kwargs).critic) is ContinuousCritic
    agent = built(**AgentTerms().sac_kwargs())
    assert isinstance(agent.policy, BatchedCriticPolicy)
    assert isinstance(agent.critic, BatchedCritic) and isinstance(agent.critic_target, BatchedCritic)
    with pytest.raises(ValueError, match=r"policy\.agent\.batched_critics"):
        AgentTerms(batched_critics="yes")


def test_the_batched_agent_saves_and_loads_as_an_sb3_model(tmp_path):
    agent = built(ExploreSAC, policy_penalty=1e-3, grad_clip=5.0, batched_critics=True)
    after(agent, 5)
    path = save_agent(agent, tmp_path / "policy")
    loaded = SAC.load(path, device="cpu")
    assert isinstance(loaded.critic, BatchedCritic)
    states = replay_arrays()[0][:7]
    np.testing.assert_array_equal(loaded.predict(states, deterministic=True)[0],
                                  agent.predict(states, deterministic=True)[0])
    torch.testing.assert_close(everything(loaded), everything(agent), rtol=0, atol=0)
    resumed = built(ExploreSAC, policy_penalty=1e-3, grad_clip=5.0, batched_critics=True)
    load_agent_state(resumed, copy.deepcopy(agent_state(agent)))  # hx's checkpoint of the agent, as read from its file
    torch.testing.assert_close(after(resumed, 3), after(agent, 3), rtol=0, atol=0)


@pytest.mark.parametrize("alpha", [0.02, "auto"])
def test_hx_s_sac_with_its_own_adam_trains_as_sb3_s_sac_does(alpha):
    """hx's SAC (hx.sb3.eager_sac: hx's Adam for the actor, the critics and a learned temperature)
    against SB3's, bit for bit."""
    sb3 = built(SAC, alpha)
    mine = built(EagerSAC, alpha)
    assert type(mine.critic.optimizer) is EagerAdam and type(sb3.critic.optimizer) is torch.optim.Adam
    assert (mine.ent_coef_optimizer is None) == (alpha == 0.02)
    torch.testing.assert_close(after(mine, 8), after(sb3, 8), rtol=0, atol=0)
