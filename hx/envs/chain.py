"""The deterministic, randomized chain of the paper's toy experiment.

NChain-v0 with 40 states instead of 10, and its stochastic "slip" replaced by a fixed, seeded
flip per state of which action moves right [supp, "Toy Chain Environment"]; docs/methods.md section 4.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from hx.core.params import Int, Rule
from hx.envs.finite import FiniteEnv

#: Reward for arriving in state 0 (the near, small reward of NChain).
SMALL_REWARD = 0.001
#: Reward for arriving in state N - 1 (the far, large reward).
LARGE_REWARD = 1.0


class ChainEnv(FiniteEnv):
    """A chain of ``n_states`` states; start in state 1; one action moves right, the other left.

    Which of the two actions moves right is drawn once per state from
    ``numpy.random.default_rng(layout_seed)`` (``right_action``, shape (N,)); the layout does not
    depend on the seed given to ``reset``, so all episodes and all run seeds of one configuration
    see the same chain. Moves clamp at both ends. The reward is ``SMALL_REWARD`` when the next
    state is 0, ``LARGE_REWARD`` when it is N - 1, else 0. Observations are one-hot float32
    vectors of length N. Episodes are truncated (never terminated) after ``episode_length`` steps.
    A :class:`~hx.envs.finite.FiniteEnv`: its coverage metric is the default one (pairs tried,
    states visited).

    Args:
        n_states: number of states N (>= 2).
        layout_seed: seed of the per-state flip.
        episode_length: steps per episode; None means ``n_states + 9`` (49 for N = 40).
        render_mode: None or ``"ansi"`` (a text picture of the chain).

    Raises:
        ValueError: on an argument out of range, naming it, its value and what is allowed.
    """

    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "n_states": Int(2), "layout_seed": Int(0), "episode_length": Int(1, optional=True)}

    def __init__(
        self,
        n_states: int = 40,
        layout_seed: int = 0,
        episode_length: int | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.check_params({"n_states": n_states, "layout_seed": layout_seed, "episode_length": episode_length})
        self.layout_seed = int(layout_seed)
        # right_action: (N,) the action (0 or 1) that moves right in each state.
        layout_rng = np.random.default_rng(self.layout_seed)
        self.right_action = layout_rng.integers(0, 2, size=int(n_states)).astype(np.int64)
        length = int(n_states) + 9 if episode_length is None else int(episode_length)
        self.setup(self._build_transition_table(int(n_states)), start_state=1, episode_length=length,
                   render_mode=render_mode)

    def _build_transition_table(self, n_states: int) -> np.ndarray:
        states = np.arange(n_states)
        right = np.minimum(states + 1, n_states - 1)
        left = np.maximum(states - 1, 0)
        table = np.empty((n_states, 2), dtype=np.int64)
        table[states, self.right_action] = right
        table[states, 1 - self.right_action] = left
        return table  # (N, 2)

    def reward_of(self, next_state: int) -> float:
        """Extrinsic reward for arriving in ``next_state``."""
        if next_state == self.n_states - 1:
            return LARGE_REWARD
        if next_state == 0:
            return SMALL_REWARD
        return 0.0

    def picture(self) -> str:
        cells = ["o"] * self.n_states
        cells[self._state] = "X"
        return "".join(cells)
