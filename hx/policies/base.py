"""The contract of an exploration policy: what it handles and needs, and what a loop may ask of it.

Start-up validation reads what a policy declares from its contract (hx.policies.contracts, which
each policy class inherits; hx.core.contracts finds it from the config's ``_target_``); the explore
loop of continuous envs calls the methods of :class:`ExplorationPolicy`, never probes for them. A new policy subclasses
one of them, sets what differs and overrides what it has; ``act`` is the only method without a
default.
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

from hx.core.buffer import TransitionBuffer
from hx.core.checkpoint import CheckpointHook
from hx.policies.contracts import ExplorationContract, PolicyContract


class Policy(PolicyContract):
    """Base of every exploration policy. What it declares for start-up validation (``families``,
    ``needs_model``, ``needs_reward``, ``imagined_only``, ``transferable``, ``check_choices``) is its
    contract, :class:`hx.policies.contracts.PolicyContract`; each policy class inherits its own."""


class ExplorationPolicy(ExplorationContract, Policy):
    """Base of the exploration policies of continuous envs, and what their loop may call; what they
    declare (``retrain_each_episode``, ``drives_env``) is :class:`hx.policies.contracts.ExplorationContract`."""

    def run(self, env: gym.Env, steps: int, warmup_steps: int, *, checkpoint: CheckpointHook | None = None,
            snapshot: Callable[[], dict] | None = None, resumed: dict | None = None,
            restore: Callable[[], None] | None = None) -> None:
        """Drive ``env`` for ``steps`` real steps itself (only when ``drives_env``)."""
        raise NotImplementedError(f"{type(self).__name__} does not drive the env (drives_env is False)")

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action to take in the real env at ``obs``."""
        raise NotImplementedError

    def update(self, buffer: TransitionBuffer, state: np.ndarray) -> dict[str, float] | None:
        """Retrain after a refit of the model (or at an episode start, see above).

        Args:
            buffer: the exploration buffer (all real transitions so far).
            state: (d,) the real state the policy acts from next.

        Returns:
            Stats to log, or None.
        """
        return None

    def get_state(self) -> dict:
        """Everything a checkpoint needs to continue exactly."""
        return {}

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`'s output."""

    def save(self, path: Path) -> Path | None:
        """Save the final policy as a run artifact; the path written, or None if nothing to save."""
        return None
