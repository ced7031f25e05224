"""A small deterministic 2-D grid world: the second finite env (``env=grid``).

It exists to show (and test) that a finite env is one class and one yaml: the discrete explore
loop, MCTS in the tabulated models and the coverage metric read it only through
:class:`hx.envs.finite.FiniteEnv`. Not an experiment of the paper.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from hx.core.params import Int, Rule
from hx.envs.finite import FiniteEnv

#: The four moves as (dx, dy): up, down, left, right.
MOVES = np.array([[0, 1], [0, -1], [-1, 0], [1, 0]], dtype=np.int64)  # (4, 2)
#: Reward for arriving in the far corner (width - 1, height - 1); 0 elsewhere.
GOAL_REWARD = 1.0


class GridEnv(FiniteEnv):
    """A ``width`` x ``height`` grid; start in the corner (0, 0); four actions, each a move.

    State ``s = y * width + x``. Which action makes which of the four moves is drawn once per cell
    from ``numpy.random.default_rng(layout_seed)`` (``moves``, shape (S, 4): a permutation per cell,
    as the chain flips its two actions per state), so a planner cannot assume that an action means
    the same in every cell. Moves into a wall leave the agent where it is. Observations are one-hot
    float32 vectors of length S; the reward is ``GOAL_REWARD`` on arriving in the far corner.
    Episodes are truncated (never terminated) after ``episode_length`` steps. Its coverage metric
    is the default one of a finite env (pairs tried, states visited).

    Args:
        width: cells along x (>= 2).
        height: cells along y (>= 1).
        layout_seed: seed of the per-cell permutation of the moves.
        episode_length: steps per episode; None means ``2 * (width + height)``.
        render_mode: None or ``"ansi"`` (a text picture of the grid).

    Raises:
        ValueError: on an argument out of range, naming it, its value and what is allowed.
    """

    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "width": Int(2), "height": Int(1), "layout_seed": Int(0), "episode_length": Int(1, optional=True)}

    def __init__(self, width: int = 5, height: int = 5, layout_seed: int = 0, episode_length: int | None = None,
                 render_mode: str | None = None) -> None:
        self.check_params({"width": width, "height": height, "layout_seed": layout_seed,
                           "episode_length": episode_length})
        self.width, self.height = int(width), int(height)
        cells = self.width * self.height
        rng = np.random.default_rng(int(layout_seed))
        self.moves = np.stack([rng.permutation(4) for _ in range(cells)])  # (S, 4): action -> move
        length = 2 * (self.width + self.height) if episode_length is None else int(episode_length)
        self.setup(self._build_transition_table(cells), start_state=0, episode_length=length, render_mode=render_mode)

    def _build_transition_table(self, cells: int) -> np.ndarray:
        states = np.arange(cells)
        xy = np.stack([states % self.width, states // self.width], axis=1)  # (S, 2)
        moved = xy[:, None, :] + MOVES[self.moves]  # (S, 4, 2)
        moved[..., 0] = moved[..., 0].clip(0, self.width - 1)
        moved[..., 1] = moved[..., 1].clip(0, self.height - 1)
        return moved[..., 1] * self.width + moved[..., 0]  # (S, 4)

    def reward_of(self, next_state: int) -> float:
        """``GOAL_REWARD`` on arriving in the far corner, else 0."""
        return GOAL_REWARD if next_state == self.n_states - 1 else 0.0

    def picture(self) -> str:
        cells = np.full((self.height, self.width), "o")
        cells[self._state // self.width, self._state % self.width] = "X"
        return "\n".join("".join(row) for row in cells[::-1])  # y up
