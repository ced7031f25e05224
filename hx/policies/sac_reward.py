"""Reactive exploration: SB3 SAC in the real env, rewarded by the current model's intrinsic reward."""
from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from hx.checkpoint import Checkpoints
from hx.models.base import DynamicsModel
from hx.params import Int
from hx.policies.base import ExplorationPolicy
from hx.policies.learn_checkpoint import LearnCheckpoints
from hx.policies.reward_wrapper import IntrinsicRewardWrapper
from hx.policies.sac_agent import SACSettings, make_sac, save_agent
from hx.policies.sac_state import load_agent_state
from hx.rewards.base import IntrinsicReward


class RewardSAC(ExplorationPolicy):
    """The ``sac_reward`` policy: SB3's own ``learn`` loop drives the real env.

    The env it is given already reports every transition to the experiment (which stores it and
    refits the model every k steps); this policy only wraps the reward and lets SB3 train, with
    ``warmup_steps`` uniformly random actions first (SB3's ``learning_starts``).

    Args:
        model: the dynamics model (None for ``rnd``, whose reward carries its own networks).
        reward: the intrinsic reward.
        sac: SAC hyper-parameters (:class:`SACSettings` or a mapping of its fields).
        train_freq, gradient_steps: SB3's update schedule (one update per env step by default).
        seed: seeds the env's action space (warm-up actions) and first reset.
        device: torch device of the agent.
    """

    drives_env = True
    needs_reward = True
    needs_reason = "replaces the env's reward by an intrinsic reward; pick one (reward=variance|jrd|icm|rnd)"
    PARAMS = {"train_freq": Int(1), "gradient_steps": Int(1), "seed": Int(0)}

    def __init__(self, *, model: DynamicsModel | None, reward: IntrinsicReward,
                 sac: SACSettings | Mapping | None = None, train_freq: int = 1, gradient_steps: int = 1,
                 seed: int = 0, device: torch.device | str = "cpu") -> None:
        if reward is None:
            raise ValueError("sac_reward needs an intrinsic reward (reward=variance|jrd|icm|rnd)")
        self.check_params(dict(train_freq=train_freq, gradient_steps=gradient_steps, seed=seed))
        self.model, self.reward = model, reward
        self.settings = SACSettings.create(sac)
        self.train_freq, self.gradient_steps = int(train_freq), int(gradient_steps)
        self.seed, self.device = int(seed), torch.device(device)
        self.agent = None

    def run(self, env: gym.Env, steps: int, warmup_steps: int, *, checkpoints: Checkpoints | None = None,
            snapshot: Callable[[], dict] | None = None, resumed: dict | None = None,
            restore: Callable[[], None] | None = None) -> None:
        """Explore for ``steps`` real steps (the first ``warmup_steps`` random).

        With ``checkpoints``, SB3's loop checkpoints after episode ends (``snapshot()``: the
        caller's part); with ``resumed`` (such a checkpoint) the agent continues from it, once
        ``restore()`` has put back the caller's part and the generators."""
        wrapped = IntrinsicRewardWrapper(env, self.reward, self.model, self.settings.reward_scale)
        if resumed is None:
            wrapped.action_space.seed(self.seed)
        callback = None
        if checkpoints is not None:
            callback = LearnCheckpoints(checkpoints, snapshot)
            wrapped = callback.wrap(wrapped)
        self.agent = make_sac(wrapped, self.settings, device=self.device, learning_starts=warmup_steps,
                              train_freq=self.train_freq, gradient_steps=self.gradient_steps)
        if resumed is not None:
            load_agent_state(self.agent, resumed["agent"])
            if restore is not None:
                restore()
        else:
            self.agent.env.seed(self.seed)
        done = self.agent.num_timesteps
        self.agent.learn(total_timesteps=steps - done, callback=callback, reset_num_timesteps=resumed is None)

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.agent is None:
            raise RuntimeError("RewardSAC.act: the agent exists once run() has started")
        action, _ = self.agent.predict(obs, deterministic=False)
        return action

    def save(self, path: Path) -> Path | None:
        """Save the agent as an SB3 zip (loadable with ``stable_baselines3.SAC.load``); None if untrained."""
        return save_agent(self.agent, path)
