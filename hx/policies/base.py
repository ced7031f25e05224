"""What the explore loop of continuous envs may ask of an exploration policy.

A policy subclasses :class:`ExplorationPolicy` and overrides what it has; the loop calls the
methods, never probes for them. ``act`` is the only one without a default.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hx.buffer import TransitionBuffer


class ExplorationPolicy:
    """Base of the exploration policies of continuous envs.

    Attributes:
        retrain_each_episode: the loop calls :meth:`update` again at every real episode start
            (after the first refit), from the reset state: MAX discards its agent at every episode
            end and trains a fresh one from where the agent then is.
    """

    retrain_each_episode: bool = False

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
