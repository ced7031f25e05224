"""Uniformly random actions: the exploration baseline (``method=random``)."""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from hx.core.rng_state import generator_state, set_generator_state
from hx.policies.base import ExplorationPolicy
from hx.policies.contracts import RandomPolicyContract
from hx.policies.finite import FinitePolicy


class RandomPolicy(RandomPolicyContract, ExplorationPolicy, FinitePolicy):
    """Draws actions uniformly at random, ignoring everything it is given: an exploration policy
    of both families (:class:`~hx.policies.base.ExplorationPolicy`, :class:`~hx.policies.finite.FinitePolicy`).

    Args:
        action_space: a number of actions n (for ``Discrete(n)``), a ``Discrete`` space, or a
            bounded ``Box`` space.
        seed: seed of the policy's numpy Generator.

    ``act(...)`` returns an int for discrete spaces and a float array of the Box's shape and dtype
    otherwise; it accepts (and ignores) the arguments of ``FinitePolicy.act``.
    """

    def __init__(self, action_space: int | spaces.Space, seed: int = 0) -> None:
        if isinstance(action_space, (int, np.integer)) and not isinstance(action_space, bool):
            if action_space < 1:
                raise ValueError(f"RandomPolicy: n_actions must be >= 1, got {action_space!r}")
            action_space = spaces.Discrete(int(action_space))
        if isinstance(action_space, spaces.Box) and not action_space.is_bounded("both"):
            raise ValueError("RandomPolicy: a Box action space must be bounded on both sides")
        if not isinstance(action_space, (spaces.Discrete, spaces.Box)):
            raise ValueError(
                f"RandomPolicy: action_space must be an int, Discrete or Box, got {action_space!r}"
            )
        self.action_space = action_space
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)

    def act(self, *args: Any, **kwargs: Any) -> int | np.ndarray:  # type: ignore[override]  # both families' act
        """A uniformly random action."""
        space = self.action_space
        if isinstance(space, spaces.Discrete):
            return int(space.start + self.rng.integers(space.n))
        return self.rng.uniform(space.low, space.high).astype(space.dtype)

    def get_state(self) -> dict:
        """The generator's state (for a checkpoint)."""
        return {"rng": generator_state(self.rng)}

    def set_state(self, state: dict) -> None:
        set_generator_state(self.rng, state["rng"])

    def __repr__(self) -> str:
        return f"RandomPolicy({self.action_space!r}, seed={self.seed})"
