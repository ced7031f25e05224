"""MAX's Ant Maze: the MuJoCo ant in a U-shaped corridor of 7 cells (REFERENCE.md section 4, [max]).

Built on gymnasium-robotics' ``AntMazeEnv`` (imported only in the constructor; without the
package it raises :class:`hx.envs.MissingDependency`) with the map ``U_MAZE_7`` below. Its cells
are ``CELL_SIZE = 4`` units wide (MAX's are 2; the scale is fixed by the class) and the map is
centred at the origin, row 0 at the top (largest y). The ant starts in the reset cell ``'r'``
(row 1, col 1: one end of the U, centre (-4, 4)) with gymnasium-robotics' uniform noise of
+-1 unit in x and y.
"""
from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from hx.envs import import_robotics
from hx.envs.coverage import BinCoverage

#: MAX's U-maze (rows 11111/10001/11101/10001/11111), 1 = wall, 0 = open, 'r' = the reset cell.
U_MAZE_7: list[list[int | str]] = [
    [1, 1, 1, 1, 1],
    [1, "r", 0, 0, 1],
    [1, 1, 1, 0, 1],
    [1, 0, 0, 0, 1],
    [1, 1, 1, 1, 1],
]
#: Width of one maze cell in MuJoCo units (gymnasium-robotics' AntMaze maze_size_scaling).
CELL_SIZE = 4.0
#: Torso x, y in the observation: they come FIRST, so the observation is the ant's own
#: [qpos (x, y, z, quaternion, 8 joints), qvel (14)] = 29 values (+ 78 with contact_forces).
XY_SLICE = slice(0, 2)


class AntMazeExploreEnv(gymnasium.Env):
    """The ant in ``U_MAZE_7`` with no external reward and no goal in the observation.

    Observation (float32): ``[x, y, <AntMazeEnv's "observation">]``, i.e. ``achieved_goal``
    (torso x, y) followed by the ant's z, orientation, joint angles and all velocities; 29 values
    (107 with ``contact_forces``). The maze's goal is drawn as usual but never reset
    (``reset_target=False``), never observed and never rewarded: the reward is always 0.0 and
    ``terminated`` always False (``continuing_task=True``; the ant's "unhealthy" flag is ignored
    by AntMazeEnv); the TimeLimit of the registration (300 steps) truncates.

    Args:
        maze_map: the maze (default ``U_MAZE_7``).
        contact_forces: also observe the ant's 78 clipped external contact forces (gymnasium's
            Ant-v5 default, ``include_cfrc_ext_in_observation``). Off by default: MAX's ant
            observes qpos and qvel only.
        render_mode: passed to AntMazeEnv.
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 20}  # 1 / dt

    def __init__(
        self,
        maze_map: list[list[int | str]] | None = None,
        contact_forces: bool = False,
        render_mode: str | None = None,
    ) -> None:
        import_robotics("antmaze")
        from gymnasium_robotics.envs.maze.ant_maze_v5 import AntMazeEnv

        self.maze_env = AntMazeEnv(
            render_mode=render_mode,
            maze_map=U_MAZE_7 if maze_map is None else maze_map,
            continuing_task=True,
            reset_target=False,
            include_cfrc_ext_in_observation=bool(contact_forces),
        )
        self.render_mode = render_mode
        dim = self.maze_env.observation_space["observation"].shape[0] + 2
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        self.action_space = self.maze_env.action_space  # Box(-1, 1, (8,), float32)

    @property
    def maze(self) -> Any:
        """gymnasium-robotics' Maze (cell_xy_to_rowcol, maze_size_scaling, ...)."""
        return self.maze_env.maze

    @staticmethod
    def _flat(obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([obs["achieved_goal"], obs["observation"]]).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs, info = self.maze_env.reset(seed=seed, options=options)
        return self._flat(obs), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        obs, _, _, _, _ = self.maze_env.step(action)
        return self._flat(obs), 0.0, False, False, {}

    def render(self) -> Any:
        return self.maze_env.render()

    def close(self) -> None:
        self.maze_env.close()


def open_cells(maze_map: list[list[int | str]]) -> list[tuple[int, int]]:
    """The (row, col) of every non-wall cell, row-major."""
    return [(i, j) for i, row in enumerate(maze_map) for j, v in enumerate(row) if v != 1]


class AntMazeCoverage(BinCoverage):
    """Which open cells of the maze the torso (x, y) = ``obs[:, XY_SLICE]`` has been in.

    Bin k is the k-th open cell of ``maze_map`` in row-major order (for ``U_MAZE_7``:
    (1,1) (1,2) (1,3) (2,3) (3,1) (3,2) (3,3)), so ``coverage`` is the fraction of the 7 open
    cells visited and ``cells_visited`` their number. The cell of (x, y) follows
    gymnasium-robotics' ``Maze.cell_xy_to_rowcol``: row ``floor((H s / 2 - y) / s)``, column
    ``floor((x + W s / 2) / s)`` for an H x W map of cells of size s. Positions in a wall or off
    the map belong to no bin. :meth:`map_counts` gives the counts as the H x W map (heatmap).

    Args:
        maze_map: the maze (default ``U_MAZE_7``).
        cell_size: the cell width s (``CELL_SIZE``).
    """

    name = "cells"
    axes = ("cell",)

    def __init__(self, maze_map: list[list[int | str]] | None = None, cell_size: float = CELL_SIZE) -> None:
        self.maze_map = U_MAZE_7 if maze_map is None else [list(r) for r in maze_map]
        self.cell_size = float(cell_size)
        self.cells = open_cells(self.maze_map)
        self.map_shape = (len(self.maze_map), len(self.maze_map[0]))
        lookup = np.full(self.map_shape, -1, dtype=np.int64)  # (H, W): open-cell index or -1
        for k, (i, j) in enumerate(self.cells):
            lookup[i, j] = k
        self._lookup = lookup
        self.grid_shape = (len(self.cells),)
        super().__init__()

    def rowcol(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) torso positions -> (N,) rows and (N,) columns of the map (may be off the map)."""
        h, w = self.map_shape
        s = self.cell_size
        row = np.floor((h * s / 2 - xy[:, 1]) / s).astype(np.int64)
        col = np.floor((xy[:, 0] + w * s / 2) / s).astype(np.int64)
        return row, col

    def bin_index(self, obs: np.ndarray) -> np.ndarray:
        row, col = self.rowcol(obs[:, XY_SLICE])
        h, w = self.map_shape
        inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
        idx = np.full(row.shape, -1, dtype=np.int64)
        idx[inside] = self._lookup[row[inside], col[inside]]
        return idx

    def positions(self, obs: np.ndarray) -> np.ndarray:
        """(N, 2) torso x, y."""
        return np.atleast_2d(obs)[:, XY_SLICE]

    def layout(self) -> tuple[np.ndarray, tuple[float, float, float, float]]:
        """The walls of the map (rows top to bottom) and its extent (x_min, x_max, y_min, y_max)."""
        h, w = self.map_shape
        s = self.cell_size
        walls = np.array([[v == 1 for v in row] for row in self.maze_map])
        return walls, (-w * s / 2, w * s / 2, -h * s / 2, h * s / 2)

    def map_counts(self) -> np.ndarray:
        """(H, W) visit counts laid out as the maze (rows top to bottom); NaN in walls."""
        out = np.full(self.map_shape, np.nan)
        for k, (i, j) in enumerate(self.cells):
            out[i, j] = self.counts[k]
        return out
