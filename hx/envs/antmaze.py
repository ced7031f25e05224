"""MAX's Ant Maze: the MuJoCo ant in a U-shaped corridor of 7 cells [max].

Built on gymnasium-robotics' maze machinery (``MazeEnv`` builds the walls, gymnasium's ``Ant-v5``
the ant; imported only in the constructor, so that without the package it raises
:class:`hx.envs.MissingDependency`). Two geometries share the code (docs/fidelity.md):

- ``env=antmaze`` (the default): MAX's ``ant_maze.xml``, cells 2 units wide and walls 6 units high
  (boxes of half-size 1 x 1 x 3 at z = 3), the ant's reset noise of MAX's ``reset_model``
  (``U(-0.1, 0.1)`` on every position coordinate, ``0.1 * N(0, 1)`` on every velocity) and MAX's
  observation noise ``N(0, 0.02^2)`` on every observed value (``NoisyEnv``, ``env_noise_stdev``).
- ``env=antmaze_wide``: gymnasium-robotics' ``AntMazeEnv`` geometry, cells 4 units wide and walls 2
  high (the ant sometimes climbs them), its position noise of +-1 unit, no observation noise.

Positions are measured from the centre of the start cell ``'r'``, x to the right and y up, as in
MAX's maze (its ant starts at the origin), so the cells of MAX's maze have their edges at
x, y = -1, 1, 3, 5: exactly MAX's ``get_state_block`` blocks.
"""
from __future__ import annotations

import contextlib
import inspect
import os
from os import path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from hx.envs import import_robotics
from hx.envs.coverage import BinCoverage

#: MAX's U-maze (its blocks, top row = largest y), 1 = wall, 0 = open, 'r' = the start cell. The
#: ant starts bottom-left and the corridor runs right, up the right side, and back left on top.
U_MAZE_7: list[list[int | str]] = [
    [1, 1, 1, 1, 1],
    [1, 0, 0, 0, 1],
    [1, 1, 1, 0, 1],
    [1, "r", 0, 0, 1],
    [1, 1, 1, 1, 1],
]
#: MAX's cell width and wall height (``ant_maze.xml``).
CELL_SIZE = 2.0
WALL_HEIGHT = 6.0
#: Torso x, y in the observation: they come FIRST, so the observation is the ant's own
#: [qpos (x, y, z, quaternion, 8 joints), qvel (14)] = 29 values (+ 78 with contact_forces).
XY_SLICE = slice(0, 2)


def start_cell(maze_map: list[list[int | str]]) -> tuple[int, int]:
    """(row, col) of the map's one ``'r'`` cell."""
    found = [(i, j) for i, row in enumerate(maze_map) for j, v in enumerate(row) if v == "r"]
    if len(found) != 1:
        raise ValueError(f"env.maze_map must have exactly one start cell 'r', found {len(found)}")
    return found[0]


def _build_maze(*, maze_map, cell_size: float, wall_height: float, position_noise: float,
                reset_noise_scale: float, contact_forces: bool, render_mode: str | None) -> Any:
    """gymnasium-robotics' AntMazeEnv with the given geometry (its own constructor fixes the cell
    size to 4 and the wall height to 2)."""
    import_robotics("antmaze")
    from gymnasium.envs.mujoco.ant_v5 import AntEnv
    from gymnasium_robotics.envs.maze.ant_maze_v5 import AntMazeEnv
    from gymnasium_robotics.envs.maze.maze_v4 import MazeEnv
    from gymnasium_robotics.utils.mujoco_utils import MujocoModelNames

    class SizedAntMaze(AntMazeEnv):
        def __init__(self) -> None:  # AntMazeEnv's constructor with the sizes as arguments
            ant_xml = path.join(path.dirname(inspect.getfile(AntEnv)), "assets/ant.xml")
            MazeEnv.__init__(self, agent_xml_path=ant_xml, maze_map=maze_map, maze_size_scaling=cell_size,
                             maze_height=wall_height / cell_size, reward_type="sparse",
                             continuing_task=True, reset_target=False, position_noise_range=position_noise)
            self.ant_env = AntEnv(xml_file=self.tmp_xml_file_path, exclude_current_positions_from_observation=False,
                                  render_mode=render_mode, reset_noise_scale=reset_noise_scale,
                                  include_cfrc_ext_in_observation=contact_forces)
            # MuJoCo has read the maze's XML: gymnasium-robotics leaves the file in the temp directory
            # (one per env built), so remove it here.
            with contextlib.suppress(OSError):
                os.remove(self.tmp_xml_file_path)
            self._model_names = MujocoModelNames(self.ant_env.model)
            self.target_site_id = self._model_names.site_name2id["target"]
            self.action_space = self.ant_env.action_space
            from hx.core.utils import flat_dim  # here: hx.core.utils imports torch, and start-up reads this module

            dim = flat_dim(self.ant_env.observation_space)
            box = lambda n: spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)  # noqa: E731
            self.observation_space = spaces.Dict(dict(observation=box(dim - 2), achieved_goal=box(2),
                                                      desired_goal=box(2)))
            self.render_mode = render_mode

    return SizedAntMaze()


class AntMazeExploreEnv(gymnasium.Env):
    """The ant in ``maze_map`` with no external reward and no goal in the observation.

    Observation (float32): ``[x, y, z, orientation, joint angles, all velocities]``: the torso's
    x, y from the start cell's centre, then the ant's own observation; 29 values (107 with
    ``contact_forces``), plus ``obs_noise`` Gaussian noise on each. The maze's goal is drawn as
    usual but never reset, observed or rewarded: the reward is always 0.0 and ``terminated`` always
    False; the TimeLimit of the registration (300 steps) truncates.

    Args:
        maze_map: the maze (default ``U_MAZE_7``), with one start cell ``'r'``.
        cell_size: width of a cell (MAX: 2; gymnasium-robotics' AntMaze: 4).
        wall_height: height of the walls (MAX: 6; gymnasium-robotics: 2).
        position_noise: uniform noise on the start x, y, in cells (gymnasium-robotics: 0.25; MAX: 0,
            its noise is ``reset_noise_scale``'s).
        reset_noise_scale: the ant's reset noise (gymnasium's Ant): ``U(-c, c)`` on every position
            coordinate, ``c * N(0, 1)`` on every velocity (MAX: 0.1; gymnasium-robotics: 0).
        obs_noise: standard deviation of the Gaussian noise on every observed value (MAX's
            ``env_noise_stdev``: 0.02), drawn from the env's own seeded generator.
        contact_forces: also observe the ant's 78 clipped external contact forces. Off by default:
            MAX's ant observes qpos and qvel only.
        render_mode: passed to the ant.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012 - gym.Env: an instance attribute
        "render_modes": ["human", "rgb_array", "depth_array"], "render_fps": 20}  # 1 / dt

    def __init__(self, maze_map: list[list[int | str]] | None = None, cell_size: float = CELL_SIZE,
                 wall_height: float = WALL_HEIGHT, position_noise: float = 0.0, reset_noise_scale: float = 0.1,
                 obs_noise: float = 0.02, contact_forces: bool = False, render_mode: str | None = None) -> None:
        maze_map = U_MAZE_7 if maze_map is None else [list(r) for r in maze_map]
        for key, value, low in (("cell_size", cell_size, 0.0), ("wall_height", wall_height, 0.0)):
            if not value > low:
                raise ValueError(f"env.{key} must be > {low}, got {value!r}")
        for key, value in (("position_noise", position_noise), ("reset_noise_scale", reset_noise_scale),
                           ("obs_noise", obs_noise)):
            if not value >= 0:
                raise ValueError(f"env.{key} must be >= 0, got {value!r}")
        row, col = start_cell(maze_map)
        self.maze_env = _build_maze(maze_map=maze_map, cell_size=float(cell_size), wall_height=float(wall_height),
                                    position_noise=float(position_noise), reset_noise_scale=float(reset_noise_scale),
                                    contact_forces=bool(contact_forces), render_mode=render_mode)
        self.origin = np.asarray(self.maze.cell_rowcol_to_xy(np.array([row, col])), dtype=np.float64)  # (2,)
        self.obs_noise = float(obs_noise)
        self.render_mode = render_mode
        dim = self.maze_env.ant_env.observation_space.shape[0]
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        self.action_space = self.maze_env.action_space  # Box(-1, 1, (8,), float32)

    @property
    def maze(self) -> Any:
        """gymnasium-robotics' Maze (cell_xy_to_rowcol, maze_size_scaling, ...), in its own frame
        (the map centred at the origin)."""
        return self.maze_env.maze

    def _flat(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        flat = np.concatenate([obs["achieved_goal"] - self.origin, obs["observation"]])
        if self.obs_noise > 0:
            flat = flat + self.np_random.normal(0.0, self.obs_noise, size=flat.shape)
        return flat.astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs, _info = self.maze_env.reset(seed=seed, options=options)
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

    Bin k is the k-th open cell of ``maze_map`` in row-major order, so ``coverage`` is the fraction
    of the 7 open cells visited and ``cells_visited`` their number. With (x, y) measured from the
    centre of the start cell (r0, c0), the cell is column ``c0 + floor((x + s/2) / s)`` and row
    ``r0 - floor((y + s/2) / s)`` for cells of size s: for MAX's maze (s = 2) the edges are at
    x, y = -1, 1, 3, 5, MAX's ``get_state_block``. Positions in a wall or off the map belong to no
    bin. :meth:`map_counts` gives the counts as the H x W map (heatmap).

    Args:
        maze_map: the maze (default ``U_MAZE_7``).
        cell_size: the cell width s (``CELL_SIZE``).
    """

    name = "cells"
    axes = ("cell",)

    def __init__(self, maze_map: list[list[int | str]] | None = None, cell_size: float = CELL_SIZE) -> None:
        self.maze_map = U_MAZE_7 if maze_map is None else [list(r) for r in maze_map]
        self.cell_size = float(cell_size)
        self.start = start_cell(self.maze_map)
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
        s = self.cell_size
        row = self.start[0] - np.floor((xy[:, 1] + s / 2) / s).astype(np.int64)
        col = self.start[1] + np.floor((xy[:, 0] + s / 2) / s).astype(np.int64)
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
        s = self.cell_size
        h, w = self.map_shape
        walls = np.array([[v == 1 for v in row] for row in self.maze_map])
        x_min, y_max = -(self.start[1] + 0.5) * s, (self.start[0] + 0.5) * s
        return walls, (x_min, x_min + w * s, y_max - h * s, y_max)

    def map_counts(self) -> np.ndarray:
        """(H, W) visit counts laid out as the maze (rows top to bottom); NaN in walls."""
        out = np.full(self.map_shape, np.nan)
        for k, (i, j) in enumerate(self.cells):
            out[i, j] = self.counts[k]
        return out
