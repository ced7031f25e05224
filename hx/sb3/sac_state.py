"""Checkpoint state of an SB3 SAC agent as plain tensors and arrays (no pickle, unlike SB3's own
``save`` and ``save_replay_buffer``): networks, optimizers, temperature, counters, replay buffer."""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import torch
from stable_baselines3 import SAC
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

REPLAY_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


@runtime_checkable
class ExtraState(Protocol):
    """A SAC subclass with state of its own to checkpoint (hx.task_agents.psne)."""

    def extra_state(self) -> dict: ...

    def load_extra_state(self, state: dict) -> None: ...


def replay_of(agent: OffPolicyAlgorithm) -> ReplayBuffer:
    """The agent's replay buffer (SB3 types it optional: it exists once the agent is built)."""
    if agent.replay_buffer is None:
        raise RuntimeError(f"{type(agent).__name__} has no replay buffer")
    return agent.replay_buffer


def agent_state(agent: SAC) -> dict:
    """Everything :func:`load_agent_state` needs to continue training ``agent`` exactly."""
    rb = replay_of(agent)
    n = rb.buffer_size if rb.full else rb.pos
    ent = getattr(agent, "log_ent_coef", None)
    ent_opt = getattr(agent, "ent_coef_optimizer", None)
    return {
        "policy": agent.policy.state_dict(),
        "actor_optimizer": agent.actor.optimizer.state_dict(),
        "critic_optimizer": agent.critic.optimizer.state_dict(),
        "log_ent_coef": None if ent is None else ent.detach().cpu().clone(),
        "ent_coef_optimizer": None if ent_opt is None else ent_opt.state_dict(),
        "counters": {"num_timesteps": agent.num_timesteps, "n_updates": agent._n_updates,
                     "episode_num": agent._episode_num, "learning_starts": agent.learning_starts},
        "replay": {"pos": rb.pos, "full": rb.full,
                   **{k: getattr(rb, k)[:n].copy() for k in REPLAY_ARRAYS if getattr(rb, k, None) is not None}},
        "extra": agent.extra_state() if isinstance(agent, ExtraState) else None,  # a subclass's own
    }


def load_agent_state(agent: SAC, state: dict) -> None:
    """Restore :func:`agent_state` into an agent built with the same settings and spaces."""
    agent.policy.load_state_dict(state["policy"])
    agent.actor.optimizer.load_state_dict(state["actor_optimizer"])
    agent.critic.optimizer.load_state_dict(state["critic_optimizer"])
    if state["log_ent_coef"] is not None:
        ent, ent_opt = agent.log_ent_coef, agent.ent_coef_optimizer
        if ent is None or ent_opt is None:
            raise ValueError("the state learns SAC's temperature (ent_coef=auto); this agent has a fixed one")
        with torch.no_grad():
            ent.copy_(state["log_ent_coef"].to(ent.device))
        ent_opt.load_state_dict(state["ent_coef_optimizer"])
    counters = state["counters"]
    agent.num_timesteps, agent._n_updates = int(counters["num_timesteps"]), int(counters["n_updates"])
    agent._episode_num, agent.learning_starts = int(counters["episode_num"]), int(counters["learning_starts"])
    rb, replay = replay_of(agent), state["replay"]
    for key in REPLAY_ARRAYS:
        if key in replay:
            n = replay[key].shape[0]
            getattr(rb, key)[:n] = replay[key]
    rb.pos, rb.full = int(replay["pos"]), bool(replay["full"])
    if state.get("extra") is not None:
        if not isinstance(agent, ExtraState):
            raise ValueError(f"the state has a SAC subclass's own part; {type(agent).__name__} has none")
        agent.load_extra_state(state["extra"])
