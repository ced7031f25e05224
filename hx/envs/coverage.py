"""Coverage metrics: of a finite env, the fractions of (state, action) pairs tried and of states
visited (:class:`TabularCoverage`); of a continuous env, the fraction of a fixed set of bins visited
(:class:`BinCoverage`)."""
from __future__ import annotations

import numpy as np


class TabularCoverage:
    """Cumulative coverage of a finite env with ``n_states`` x ``n_actions`` transitions: the
    default metric of :class:`hx.envs.finite.FiniteEnv` (the chain's, the grid's).

    The counts accumulate over the whole run (all episodes); read the properties at the end of
    each episode for the per-episode curve of docs/methods.md section 4. Call ``reset(state)`` with the
    state an episode starts in (the start state counts as visited once it is recorded) and
    ``update(state, action, next_state)`` after every step.

    Args:
        n_states: number of states N (>= 1).
        n_actions: number of actions A (>= 1).
    """

    def __init__(self, n_states: int, n_actions: int = 2) -> None:
        if int(n_states) < 1:
            raise ValueError(f"n_states must be an integer >= 1, got {n_states!r}")
        if int(n_actions) < 1:
            raise ValueError(f"n_actions must be an integer >= 1, got {n_actions!r}")
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        self.transition_counts = np.zeros((self.n_states, self.n_actions), dtype=np.int64)  # (N, A)
        self.visited = np.zeros(self.n_states, dtype=bool)  # (N,)

    def _check_state(self, name: str, state: int) -> int:
        state = int(state)
        if not 0 <= state < self.n_states:
            raise ValueError(f"{name} must be in [0, {self.n_states}), got {state}")
        return state

    def reset(self, state: int) -> None:
        """Record the start state of an episode as visited."""
        self.visited[self._check_state("state", state)] = True

    def update(self, state: int, action: int, next_state: int) -> None:
        """Record one transition: the pair (state, action) is tried, both states are visited."""
        state = self._check_state("state", state)
        next_state = self._check_state("next_state", next_state)
        action = int(action)
        if not 0 <= action < self.n_actions:
            raise ValueError(f"action must be in [0, {self.n_actions}), got {action}")
        self.transition_counts[state, action] += 1
        self.visited[state] = True
        self.visited[next_state] = True

    @property
    def transitions_explored(self) -> float:
        """Fraction of the N * A (state, action) pairs tried at least once."""
        return float((self.transition_counts > 0).mean())

    @property
    def states_visited(self) -> float:
        """Fraction of the N states visited (start states included once recorded)."""
        return float(self.visited.mean())

    @property
    def complete(self) -> bool:
        """Whether every (state, action) pair has been tried."""
        return bool((self.transition_counts > 0).all())

    def get_state(self) -> dict:
        return {"transition_counts": self.transition_counts.copy(), "visited": self.visited.copy()}

    def set_state(self, state: dict) -> None:
        self.transition_counts = np.asarray(state["transition_counts"], dtype=np.int64).copy()
        self.visited = np.asarray(state["visited"], dtype=bool).copy()

    def values(self) -> dict[str, float]:
        """Both fractions, keyed for logging; the first is the run's final metric."""
        return {"transitions_explored": self.transitions_explored, "states_visited": self.states_visited}


#: The chain's name for it (hx.envs.ChainCoverage).
ChainCoverage = TabularCoverage


class BinCoverage:
    """Cumulative coverage of a continuous env: the fraction of a fixed set of bins visited.

    A subclass maps observations to bins with :meth:`bin_index` and may add env-specific values in
    :meth:`extra_values` (e.g. the highest tip height). Every metric is a function of observations
    only, so it can be recomputed from a saved exploration buffer.

    Attributes (set by subclasses):
        name: short label of the bins for the logged count, e.g. ``"cells"`` -> ``cells_visited``.
        grid_shape: the bins as a grid (rows, cols) or (n,) ...; ``n_bins = prod(grid_shape)``.
        axes: labels of the grid's axes (for the heatmap artifact), one per grid dimension.
        extent: ``(x_min, x_max, y_min, y_max)`` of a 2-D grid in the axes' units, or None.
    """

    name: str = "bins"
    grid_shape: tuple[int, ...] = ()
    axes: tuple[str, ...] = ()
    extent: tuple[float, float, float, float] | None = None

    def __init__(self) -> None:
        self.counts = np.zeros(int(np.prod(self.grid_shape)), dtype=np.int64)  # (n_bins,)

    @property
    def n_bins(self) -> int:
        return self.counts.shape[0]

    def bin_index(self, obs: np.ndarray) -> np.ndarray:
        """(N, obs_dim) observations -> (N,) flat bin indices in [0, n_bins); -1 for none."""
        raise NotImplementedError

    def extra_values(self) -> dict[str, float]:
        """Env-specific values beside the bin counts (override)."""
        return {}

    def observe_extra(self, obs: np.ndarray) -> None:
        """Hook for env-specific running values, called by :meth:`update` with (N, obs_dim)."""

    def update(self, obs: np.ndarray) -> None:
        """Record observations: (obs_dim,) or (N, obs_dim)."""
        obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        idx = np.asarray(self.bin_index(obs), dtype=np.int64)
        idx = idx[idx >= 0]
        np.add.at(self.counts, idx, 1)
        self.observe_extra(obs)

    @property
    def visited(self) -> int:
        return int((self.counts > 0).sum())

    @property
    def coverage(self) -> float:
        """Fraction of the bins visited, in [0, 1]."""
        return self.visited / self.n_bins

    def values(self) -> dict[str, float]:
        """``coverage`` plus ``<name>_visited`` and the env's extra values, keyed for logging."""
        return {"coverage": self.coverage, f"{self.name}_visited": float(self.visited), **self.extra_values()}

    # Attributes of a subclass that accumulate over the run (e.g. the highest tip height), kept in
    # checkpoints beside the counts.
    running: tuple[str, ...] = ()

    def get_state(self) -> dict:
        return {"counts": self.counts.copy(), **{k: getattr(self, k) for k in self.running}}

    def set_state(self, state: dict) -> None:
        self.counts = np.asarray(state["counts"], dtype=np.int64).copy()
        for k in self.running:
            if k in state:  # a checkpoint from before a running value existed keeps the fresh one
                setattr(self, k, state[k])

    def grid(self) -> np.ndarray:
        """The visit counts shaped as ``grid_shape`` (for a heatmap)."""
        return self.counts.reshape(self.grid_shape)

    def positions(self, obs: np.ndarray) -> np.ndarray | None:
        """(N, 2) positions in the world to draw where the agent went (e.g. the ant's x, y), or None."""
        return None

    def layout(self) -> tuple[np.ndarray, tuple[float, float, float, float]] | None:
        """``(walls (H, W) bool, extent)`` of the world behind :meth:`positions`, or None."""
        return None
