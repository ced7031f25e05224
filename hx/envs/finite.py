"""The contract of a finite env (``env.family: discrete``): what the discrete explore loop and its
planners read from the env, and nothing else.

A finite env has a fixed set of S states, each with one observation, and A discrete actions. It
says which state an observation (or a step's ``info``) is, how long an episode lasts, and how its
exploration is measured. Adding one is one subclass of :class:`FiniteEnv`, one ``conf/env/*.yaml``
that picks ``family: discrete`` and a test (hx.envs.chain, hx.envs.grid).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import gymnasium
import numpy as np

from hx.envs.coverage import TabularCoverage
from hx.core.params import Declared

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

    A subclass sets ``n_states``, its spaces and ``horizon``, and implements :meth:`observations`
    and :meth:`state_of`; its ``reset`` and ``step`` report the state index as ``info["state"]``
    (or :meth:`state_in` falls back to :meth:`state_of`).
    """

    GROUP = "env"
    n_states: int

    @property
    def horizon(self) -> int:
        """Steps per episode: the env truncates itself after this many (the planners' lookahead)."""
        raise NotImplementedError

    def observations(self) -> np.ndarray:
        """Every observation, (S, do) float32: row i is the observation of state i."""
        raise NotImplementedError

    def state_of(self, obs: np.ndarray) -> int:
        """The state index of an observation (do,)."""
        raise NotImplementedError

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
