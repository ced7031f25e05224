"""Env wrappers of hx's own (beside the envs): a tap that reports every transition."""
from __future__ import annotations

from typing import Any, Protocol

import gymnasium as gym
import numpy as np


class TransitionSink(Protocol):
    """What :class:`RecordTransitions` reports to (the explore experiment's recorder)."""

    def on_reset(self, obs: np.ndarray) -> None: ...

    def on_step(self, obs: np.ndarray, action: np.ndarray, next_obs: np.ndarray, reward: float,
                episode_over: bool) -> None: ...


class RecordTransitions(gym.Wrapper):
    """Reports each reset and each real transition ``(s, a, s', task reward)`` to a sink.

    Whoever steps the env (hx's loop or SB3's ``learn``), every real transition passes through here
    exactly once, so the exploration buffer, the coverage metric and the refit schedule see the
    same stream either way.
    """

    def __init__(self, env: gym.Env, sink: TransitionSink) -> None:
        super().__init__(env)
        self.sink = sink
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._obs = obs
        self.sink.on_reset(obs)
        return obs, info

    def step(self, action):
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        self.sink.on_step(self._obs, np.asarray(action), next_obs, float(reward), bool(terminated or truncated))
        self._obs = next_obs
        return next_obs, reward, terminated, truncated, info
