"""Checkpoint state of an SB3 SAC agent as plain tensors and arrays (no pickle, unlike SB3's own
``save`` and ``save_replay_buffer``): networks, optimizers, temperature, counters, replay buffer."""
from __future__ import annotations

import torch
from stable_baselines3 import SAC

REPLAY_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def agent_state(agent: SAC) -> dict:
    """Everything :func:`load_agent_state` needs to continue training ``agent`` exactly."""
    rb = agent.replay_buffer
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
        "extra": agent.extra_state() if hasattr(agent, "extra_state") else None,  # a subclass's own
    }


def load_agent_state(agent: SAC, state: dict) -> None:
    """Restore :func:`agent_state` into an agent built with the same settings and spaces."""
    agent.policy.load_state_dict(state["policy"])
    agent.actor.optimizer.load_state_dict(state["actor_optimizer"])
    agent.critic.optimizer.load_state_dict(state["critic_optimizer"])
    if state["log_ent_coef"] is not None:
        with torch.no_grad():
            agent.log_ent_coef.copy_(state["log_ent_coef"].to(agent.log_ent_coef.device))
        agent.ent_coef_optimizer.load_state_dict(state["ent_coef_optimizer"])
    counters = state["counters"]
    agent.num_timesteps, agent._n_updates = int(counters["num_timesteps"]), int(counters["n_updates"])
    agent._episode_num, agent.learning_starts = int(counters["episode_num"]), int(counters["learning_starts"])
    rb, replay = agent.replay_buffer, state["replay"]
    for key in REPLAY_ARRAYS:
        if key in replay:
            n = replay[key].shape[0]
            getattr(rb, key)[:n] = replay[key]
    rb.pos, rb.full = int(replay["pos"]), bool(replay["full"])
    if state.get("extra") is not None:
        agent.load_extra_state(state["extra"])
