"""The contract of a finite env (``env.family: discrete``): what the discrete explore loop and its
planners read from the env, and nothing else.

A finite env has a fixed set of S states, each with one observation, and A discrete actions. It
says which state an observation (or a step's ``info``) is, how long an episode lasts, and how its
exploration is measured. Adding one is one subclass of :class:`FiniteEnv`, one ``conf/env/*.yaml``
that picks ``family: discrete`` and a test (hx.envs.chain, hx.envs.grid).

What a deterministic finite env with one-hot observations has beyond its layout is written here once:
a subclass builds its (S, A) table of next states and calls :meth:`FiniteEnv.setup`, and inherits
``reset``, ``step``, the observations, ``state_of``, ``horizon`` and the render-mode check; it keeps
its layout, its reward (:meth:`FiniteEnv.reward_of`) and its picture (:meth:`FiniteEnv.picture`).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import gymnasium
import numpy as np

from hx.core.params import Declared
from hx.envs.coverage import TabularCoverage

if TYPE_CHECKING:
    import torch


class FiniteCoverage(Protocol):
    """What the discrete loop asks of a finite env's coverage metric (hx.envs.coverage.TabularCoverage).

    ``reset(state)`` at every episode start, ``update(state, action, next_state)`` after every step;
    ``values()`` is logged after every episode (step = episode), its first key is the run's final
    metric; ``complete`` ends a run with ``experiment.stop_when_complete``; ``transition_counts``
    (S, A) is drawn as the visits figure.
    """

    transition_counts: np.ndarray

    def reset(self, state: int) -> None: ...

    def update(self, state: int, action: int, next_state: int) -> None: ...

    def values(self) -> dict[str, float]: ...

    @property
    def complete(self) -> bool: ...

    def get_state(self) -> dict: ...

    def set_state(self, state: dict) -> None: ...


class FiniteEnv(Declared, gymnasium.Env):
    """Base of the finite envs: S states with one observation each, ``Discrete(A)`` actions.

    Attributes:
        n_states: the number of states S.
        episode_length: steps per episode (:attr:`horizon`).
        start_state: the state every episode starts in.

    A subclass with a table of next states calls :meth:`setup` from its ``__init__`` and implements
    :meth:`reward_of` (and :meth:`picture` for ``render_mode="ansi"``). Another kind of finite env sets
    ``n_states``, its spaces and ``horizon`` itself and overrides :meth:`observations`, :meth:`state_of`,
    ``reset`` and ``step``, which report the state index as ``info["state"]`` (or :meth:`state_in`
    falls back to :meth:`state_of`).
    """

    GROUP = "env"
    metadata: dict[str, Any] = {"render_modes": ["ansi"], "render_fps": 4}  # noqa: RUF012 - gym.Env: an instance attribute
    n_states: int
    episode_length: int
    start_state: int

    def setup(self, table: np.ndarray, *, start_state: int, episode_length: int, render_mode: str | None) -> None:
        """Make this env the deterministic one of ``table`` (S, A): ``table[s, a]`` is the next state.

        Raises:
            ValueError: for a render mode other than None and those of ``metadata``.
        """
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._table = np.asarray(table, dtype=np.int64)  # (S, A)
        self.n_states = int(self._table.shape[0])
        self.start_state, self.episode_length = int(start_state), int(episode_length)
        self.observation_space = gymnasium.spaces.Box(0.0, 1.0, shape=(self.n_states,), dtype=np.float32)
        self.action_space = gymnasium.spaces.Discrete(int(self._table.shape[1]))
        self._state, self._steps = self.start_state, 0

    @property
    def horizon(self) -> int:
        """Steps per episode: the env truncates itself after this many (the planners' lookahead)."""
        return self.episode_length

    def observations(self) -> np.ndarray:
        """Every observation, (S, do) float32: row i is the observation of state i (one-hot here)."""
        return np.eye(self.n_states, dtype=np.float32)

    def state_of(self, obs: np.ndarray) -> int:
        """The state index of an observation (do,): the argmax of the one-hot vector here."""
        obs = np.asarray(obs)
        if obs.shape != (self.n_states,):
            raise ValueError(f"obs must have shape ({self.n_states},), got {obs.shape}")
        return int(np.argmax(obs))

    @property
    def state(self) -> int:
        """The current state index."""
        return self._state

    def transition_table(self) -> np.ndarray:
        """Next state per (state, action), (S, A) int64 (a copy)."""
        return self._table.copy()

    def reward_of(self, next_state: int) -> float:
        """The extrinsic reward for arriving in ``next_state``."""
        raise NotImplementedError

    def picture(self) -> str:
        """A text picture of the env with the current state marked (``render_mode="ansi"``)."""
        raise NotImplementedError

    def _obs(self) -> np.ndarray:
        obs = np.zeros(self.n_states, dtype=np.float32)
        obs[self._state] = 1.0
        return obs

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._state, self._steps = self.start_state, 0
        return self._obs(), {"state": self._state}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self.action_space.contains(action):
            raise ValueError(f"action must be in [0, {n_actions(self)}), got {action!r}")
        self._state = int(self._table[self._state, int(action)])
        self._steps += 1
        truncated = self._steps >= self.episode_length
        return self._obs(), self.reward_of(self._state), False, truncated, {"state": self._state}

    def render(self) -> str | None:
        return self.picture() if self.render_mode == "ansi" else None

    def state_in(self, obs: np.ndarray, info: dict[str, Any]) -> int:
        """The state index a reset or step left: ``info["state"]`` where given, else :meth:`state_of`."""
        return int(info["state"]) if "state" in info else self.state_of(obs)

    def coverage(self) -> FiniteCoverage:
        """A fresh coverage metric: by default the fractions of (state, action) pairs tried and of
        states visited (:class:`hx.envs.coverage.TabularCoverage`)."""
        return TabularCoverage(self.n_states, n_actions(self))


def finite_env(env: gymnasium.Env) -> FiniteEnv:
    """The finite env under a made env's wrappers."""
    finite = env.unwrapped
    if not isinstance(finite, FiniteEnv):
        raise TypeError(f"{type(finite).__name__} is not a finite env (hx.envs.finite.FiniteEnv)")
    return finite


def n_actions(env: gymnasium.Env) -> int:
    """A: the number of actions of an env with ``Discrete(A)`` actions."""
    space = env.action_space
    if not isinstance(space, gymnasium.spaces.Discrete):
        raise TypeError(f"expected Discrete actions, got {space}")
    return int(space.n)


def episode_horizon(env: gymnasium.Env) -> int:
    """Steps per episode of a made finite env: a TimeLimit's where one is registered, else the env's."""
    limit = env.spec.max_episode_steps if env.spec is not None else None
    return int(limit or finite_env(env).horizon)


def one_hot_actions(n_actions: int, device: torch.device | str | None = None) -> torch.Tensor:
    """(A, A) float32: row a is action a as the models and the buffer read it (one-hot)."""
    import torch  # here: start-up validation imports this module's env classes before torch

    return torch.eye(n_actions, device=device)
