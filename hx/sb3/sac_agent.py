"""SB3 SAC built from one of the paper's hyper-parameter sets (conf/sac: Table 1's rows).

hx never reimplements SAC: this module only maps the paper's names onto Stable-Baselines3's.
SB3's SAC is SAC v2 (twin Q, no value network); the paper's task agent was SAC v1.

Reward scale: the paper's SAC v1 multiplies rewards by a scale (5 on HalfCheetah) at a fixed
temperature alpha. hx keeps that literally: the env (or the imagination VecEnv) multiplies the
reward it hands to SB3 by ``reward_scale`` and SB3's ``ent_coef`` is ``alpha``.

The settings (:class:`SACSettings`) and what SAC needs of an env (``SAC_FAMILIES``) are declared in
hx.sb3.sac_settings, which imports neither torch nor SB3 (start-up validation reads them), and are
re-exported here.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import SAC  # also the type hx's policies, experiments and entry points name
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.callbacks import BaseCallback

from hx.sb3.batched_critic import BatchedCriticPolicy
from hx.sb3.eager_sac import EagerSAC
from hx.sb3.logger import MLflowOutputFormat, sb3_logger
from hx.sb3.sac_settings import SAC_FAMILIES, SAC_NEEDS, SAC_POLICY_REASON, SACSettings  # noqa: F401  (declared torch-free)
from hx.sb3.sac_state import replay_of


def make_sac(env, settings: SACSettings, *, device: torch.device | str, learning_starts: int = 0,
             train_freq: int | tuple[int, str] = 1, gradient_steps: int = 1, cls: type[SAC] = EagerSAC,
             normalized_states: bool = False, batched_critics: bool = False, log: MLflowOutputFormat | None = None,
             **extra) -> SAC:
    """An SB3 SAC (or subclass ``cls``, given ``extra`` arguments) on ``env`` with these settings,
    whose logger writes its training diagnostics to ``log`` only (None: nowhere; see
    hx.sb3.logger for who dumps it). With ``normalized_states`` its actor and critics
    read states through :class:`hx.sb3.explore_sac.NormalizedStates` (identity until set); with
    ``batched_critics`` its twin critics are one :class:`hx.sb3.batched_critic.BatchedCritic`.

    No ``seed`` is passed to SB3 on purpose: SB3 would reseed torch's global RNG at every agent
    built, which replays the dynamics model's random draws whenever a fresh agent is made. hx seeds
    the process once (``hx.core.utils.seed_everything``) and the env's spaces itself.
    """
    # Adam with its fused kernel: the same update as SB3's default Adam (to float rounding) in one pass
    # over all tensors instead of a Python loop per tensor (make bench: sac_update).
    policy_kwargs: dict = {"net_arch": list(settings.hidden_sizes), "optimizer_kwargs": {"fused": True}}
    if normalized_states:
        from hx.sb3.explore_sac import NormalizedStates  # explore_sac builds on this module

        policy_kwargs["features_extractor_class"] = NormalizedStates
    agent = cls(
        BatchedCriticPolicy if batched_critics else "MlpPolicy",
        env,
        learning_rate=settings.learning_rate,
        buffer_size=settings.buffer_size,
        learning_starts=learning_starts,
        batch_size=settings.batch_size,
        tau=settings.tau,
        gamma=settings.gamma,
        train_freq=train_freq,
        gradient_steps=gradient_steps,
        ent_coef=settings.alpha,
        policy_kwargs=policy_kwargs,
        device=device,
        verbose=0,
        **extra,
    )
    agent.set_logger(sb3_logger(log))
    return agent


def learn(agent: SAC, steps: int, callbacks: Sequence[BaseCallback], *, reset: bool) -> None:
    """SB3's ``learn`` for ``steps`` more env steps, calling ``callbacks`` in order; ``reset``: the
    agent's step count starts afresh (False: a resumed agent continues its own). The logger is
    dumped by a callback (:class:`hx.sb3.logger.DumpWhenDue`), never by SB3's count of episodes."""
    agent.learn(total_timesteps=steps, callback=list(callbacks), reset_num_timesteps=reset,
                log_interval=None)  # type: ignore[arg-type]  # None: no episode-count dumps


def save_agent(agent: SAC | None, path) -> Path | None:
    """Save an SB3 agent as a zip (loadable with ``stable_baselines3.SAC.load``); the path written,
    or None when there is no agent yet."""
    if agent is None:
        return None
    agent.save(path)
    return Path(str(path) if str(path).endswith(".zip") else f"{path}.zip")


#: Where the classes SB3 pickles into a saved agent (its policy class, the policy's features
#: extractor) lived before the adapter had a package of its own: agents saved then name these modules.
MOVED_MODULES = {"hx.policies.batched_critic": "hx.sb3.batched_critic", "hx.policies.explore_sac": "hx.sb3.explore_sac"}


def load_sac(path: str | Path, device: torch.device | str = "cpu") -> SAC:
    """The SB3 SAC saved at ``path`` (a ``policy.zip`` or ``task_policy.zip``), on ``device``.

    An agent saved by an earlier hx names its policy's classes by the modules they had then
    (:data:`MOVED_MODULES`); those names are made to resolve to the modules of now while it loads.
    """
    import importlib
    import sys

    added = [old for old in MOVED_MODULES if old not in sys.modules]
    for old in added:
        sys.modules[old] = importlib.import_module(MOVED_MODULES[old])
    try:
        return EagerSAC.load(path, device=device)
    finally:
        for old in added:
            del sys.modules[old]


def real_replay(agent: SAC, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
                next_obs: np.ndarray) -> ReplayBuffer:
    """A replay buffer of ``agent``'s spaces holding every one of the N real transitions (N, ...).

    The agent's own buffer stores rows of its ``n_envs`` (the imagination's actors) and samples
    only whole rows, so it cannot hold N transitions when N is not a multiple of n_envs; this one
    has one transition per row, as MAX's replay does. Actions are given in the env's action space
    and stored as SB3 stores its own (rescaled to [-1, 1]); none is marked done (the real episodes
    were truncated by time, never terminated).
    """
    n = obs.shape[0]
    replay = ReplayBuffer(n + 1, agent.observation_space, agent.action_space, device=agent.device, n_envs=1)
    replay.observations[:n, 0] = obs
    replay.next_observations[:n, 0] = next_obs
    replay.actions[:n, 0] = agent.policy.scale_action(actions)
    replay.rewards[:n, 0] = rewards
    replay.pos = n
    return replay


def add_transitions(agent: SAC, obs: np.ndarray, actions: np.ndarray, rewards: np.ndarray,
                    next_obs: np.ndarray) -> int:
    """Append real transitions (N, ...) to ``agent``'s replay buffer, in whole rows of its n_envs.

    SB3's buffer stores one row of ``n_envs`` transitions per add, so the last N mod n_envs
    transitions - the newest - are dropped (``policy.real_transitions=whole_rows``, hx's earlier
    behaviour; :func:`real_replay` keeps them all). Stored as :func:`real_replay` stores them.
    Returns the number of transitions added.
    """
    n_envs = replay_of(agent).n_envs
    rows = obs.shape[0] // n_envs
    if rows == 0:
        return 0
    scaled = agent.policy.scale_action(actions)
    no_done = np.zeros(n_envs, dtype=bool)
    infos: list[dict[str, Any]] = [{} for _ in range(n_envs)]
    for r in range(rows):
        part = slice(r * n_envs, (r + 1) * n_envs)
        replay_of(agent).add(obs[part], next_obs[part], scaled[part], rewards[part], no_done, infos)
    return rows * n_envs
