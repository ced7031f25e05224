"""A task agent's warm start from an exploration policy [supp A.4]: copy the actor, warm up the buffer."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from stable_baselines3 import SAC

from hx.sb3.sac_state import replay_of


def init_actor_from(task: SAC, source: SAC) -> None:
    """Initialize ``task``'s actor with ``source``'s weights (the critics stay fresh).

    Raises:
        ValueError: if the two actors differ in architecture (e.g. other hidden sizes).
    """
    src, dst = source.actor.state_dict(), task.actor.state_dict()
    mismatched = sorted(k for k in dst if k not in src or src[k].shape != dst[k].shape)
    if mismatched or set(src) != set(dst):
        raise ValueError(
            "the exploration policy's actor cannot initialize the task agent's: their architectures "
            f"differ (mismatched tensors {mismatched[:4]}...); give both the same sac.hidden_sizes "
            "and transfer.agent.hidden_sizes"
        )
    task.actor.load_state_dict(src)


def roll_into_buffer(source: SAC, env: gym.Env, agent: SAC, steps: int, seed: int) -> list[float]:
    """Roll the frozen ``source`` policy (stochastic actions) in ``env`` for ``steps`` steps and store
    every transition in ``agent``'s replay buffer; returns the returns of the episodes that ended.

    ``env`` is the task env as the agent sees it (reward scale included), so the stored rewards are
    what the agent's own rollouts would store. Time-limit truncations are marked as such, so SB3
    still bootstraps through them.
    """
    buffer = replay_of(agent)
    obs, _ = env.reset(seed=seed)
    returns, total = [], 0.0
    for _ in range(steps):
        action, _ = source.predict(obs, deterministic=False)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        total += float(reward)
        done = terminated or truncated
        info = {"TimeLimit.truncated": bool(truncated and not terminated)}
        buffer.add(obs[None], next_obs[None], agent.policy.scale_action(action[None]),
                   np.array([reward], np.float32), np.array([done]), [info])
        obs = next_obs
        if done:
            returns.append(total)
            total = 0.0
            obs, _ = env.reset()
    return returns

