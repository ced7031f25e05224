"""The real env with its reward replaced by the intrinsic reward of the current model."""
from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch

from hx.models.base import DynamicsModel
from hx.rewards.base import IntrinsicReward


class IntrinsicRewardWrapper(gym.Wrapper):
    """``reward(s, a, s')`` of the current model in place of the env's reward (``sac_reward``).

    The model is read at step time, so the reward stored with a transition is the one the model
    gave when the transition happened (later refits do not relabel it). The env's own reward is
    kept in ``info["task_reward"]``.

    Args:
        env: the real env.
        reward: the intrinsic reward.
        model: the dynamics model whose predictions feed the reward; None for rewards that carry
            their own networks (``rnd``).
        reward_scale: factor on the returned reward (SAC v1's reward scale).
    """

    def __init__(self, env: gym.Env, reward: IntrinsicReward, model: DynamicsModel | None = None,
                 reward_scale: float = 1.0) -> None:
        super().__init__(env)
        if reward.needs_model and model is None:
            raise ValueError(f"reward {type(reward).__name__} needs a dynamics model")
        self.reward, self.model = reward, model
        self.reward_scale = float(reward_scale)
        self._obs: np.ndarray | None = None

    @torch.no_grad()
    def intrinsic(self, obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray) -> float:
        """The unscaled intrinsic reward of one transition."""
        device = self.model.device if self.model is not None else getattr(self.reward, "device", "cpu")
        s, a, s2 = (torch.as_tensor(np.asarray(x), dtype=torch.float32, device=device).reshape(1, -1)
                    for x in (obs, action, next_obs))
        if not self.reward.needs_model:  # it reads no prediction (hx.rewards.base.IntrinsicReward.needs_model)
            return float(self.reward(None, s2)[0])  # type: ignore[arg-type]
        if self.model is None:
            raise ValueError(f"{type(self.reward).__name__} reads a dynamics model's predictions; there is none")
        return float(self.reward(self.model.sample().predict(s, a), s2)[0])

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        return obs, info

    def step(self, action):
        next_obs, task_reward, terminated, truncated, info = self.env.step(action)
        info = dict(info, task_reward=task_reward)
        reward = self.reward_scale * self.intrinsic(self._obs, action, next_obs)
        self._obs = next_obs
        return next_obs, reward, terminated, truncated, info
