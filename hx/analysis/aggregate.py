"""Aggregation over seeds: mean, std and count per group of runs, and mean +- std curves.

The std is the *sample* standard deviation (ddof=1) whenever there are two or more values, the usual
reading of the paper's "mean +- std over 3 trials"; with one value it is undefined (NaN) and shown as
"(n=1)". Groups are formed from run tags, params or metrics (:func:`field`).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np

DDOF = 1  # sample std: the paper does not say; over 3 trials ddof=1 is the common choice


@dataclass(frozen=True)
class Stats:
    """Mean, sample std (NaN when n < 2) and count of a set of values."""

    mean: float
    std: float
    n: int

    def format(self, digits: int | None = None) -> str:
        """``mean +- std (n=k)`` with ``digits`` decimals (default: 0 for |mean| >= 100, else 3 significant)."""
        if self.n == 0:
            return "no runs"
        fmt = number_format(self.mean, digits)
        if math.isnan(self.std):
            return f"{fmt(self.mean)} (n={self.n})"
        return f"{fmt(self.mean)} +- {fmt(self.std)} (n={self.n})"


def number_format(reference: float, digits: int | None = None) -> Callable[[float], str]:
    """How a table shows numbers like ``reference``: ``digits`` decimals if given, else 0 decimals for
    |reference| >= 100 and 3 significant digits below."""
    if digits is not None:
        return lambda v: f"{v:.{digits}f}"
    if abs(reference) >= 100:
        return lambda v: f"{v:.0f}"
    return lambda v: f"{v:.3g}"


def summarize(values: Iterable[float]) -> Stats:
    """Mean, sample std (ddof=1; NaN for a single value) and count of ``values`` (NaNs dropped)."""
    arr = np.asarray([float(v) for v in values], dtype=np.float64)
    arr = arr[~np.isnan(arr)]
    n = int(arr.size)
    if n == 0:
        return Stats(float("nan"), float("nan"), 0)
    std = float(np.std(arr, ddof=DDOF)) if n > 1 else float("nan")
    return Stats(float(np.mean(arr)), std, n)


_SECTIONS = {"tags.": "tags", "params.": "params", "metrics.": "metrics"}


def field(run, key: str, default=None):
    """A run's value for ``key``: ``tags.x``, ``params.x`` or ``metrics.x`` explicitly, or a bare ``x``
    looked up in tags, then params, then metrics (tags and params are strings, metrics floats)."""
    for prefix, section in _SECTIONS.items():
        if key.startswith(prefix):
            return getattr(run.data, section).get(key[len(prefix):], default)
    for section in ("tags", "params", "metrics"):
        values = getattr(run.data, section)
        if key in values:
            return values[key]
    return default


def as_bool(value) -> bool | None:
    """A param's boolean ("True", "false", "1") as bool; None when missing or not a boolean."""
    if value is None:
        return None
    text = str(value).strip().lower()
    if text in ("true", "1", "yes"):
        return True
    if text in ("false", "0", "no"):
        return False
    return None


def _sort_key(key: tuple) -> tuple:
    return tuple((v is None, str(v)) for v in key)


def group(runs: Sequence, keys: Sequence[str] = ("method",)) -> dict[tuple, list]:
    """Runs grouped by their values of ``keys`` (see :func:`field`), groups sorted by key, runs in order."""
    groups: dict[tuple, list] = {}
    for run in runs:
        groups.setdefault(tuple(field(run, k) for k in keys), []).append(run)
    return {k: groups[k] for k in sorted(groups, key=_sort_key)}


def aggregate(runs: Sequence, metric: str, keys: Sequence[str] = ("method",)) -> dict[tuple, Stats]:
    """Per group of ``keys``: :class:`Stats` of the final value of ``metric`` over the group's runs
    (runs without the metric - failed, still running - do not count)."""
    return {k: summarize(r.data.metrics[metric] for r in rs if metric in r.data.metrics)
            for k, rs in group(runs, keys).items()}


@dataclass(frozen=True)
class Curve:
    """Mean +- std of several runs' curves on a common step grid."""

    steps: np.ndarray  # (T,) the common grid
    mean: np.ndarray   # (T,)
    std: np.ndarray    # (T,) sample std (ddof=1); NaN where fewer than two runs cover a step
    n: np.ndarray      # (T,) how many runs cover each step


def mean_curve(histories: Sequence[tuple[np.ndarray, np.ndarray]], grid: np.ndarray | None = None,
               hold_last: bool = False, max_points: int = 500) -> Curve:
    """Interpolate each run's (steps, values) onto one grid and take mean and sample std per step.

    Args:
        histories: per run, (steps (T_i,), values (T_i,)) as :func:`hx.analysis.store.metric_history`.
        grid: the common steps; default the union of all runs' steps (at most ``max_points`` of them,
            evenly spaced, when there are more).
        hold_last: a run that stopped early keeps its last value to the end of the grid (right for
            coverage, which never decreases, and for runs that stop once coverage is full); otherwise a
            run counts only within its own step range.
    """
    histories = [(np.asarray(s, dtype=np.float64), np.asarray(v, dtype=np.float64))
                 for s, v in histories if len(s)]
    if not histories:
        empty = np.zeros(0)
        return Curve(empty, empty, empty, np.zeros(0, dtype=np.int64))
    if grid is None:
        grid = np.unique(np.concatenate([s for s, _ in histories]))
        if grid.size > max_points:
            grid = np.linspace(grid[0], grid[-1], max_points)
    grid = np.asarray(grid, dtype=np.float64)
    values = np.full((len(histories), grid.size), np.nan)  # (R, T)
    for i, (s, v) in enumerate(histories):
        order = np.argsort(s)
        s, v = s[order], v[order]
        inside = (grid >= s[0]) & (grid <= s[-1])
        values[i, inside] = np.interp(grid[inside], s, v)
        if hold_last:
            values[i, grid > s[-1]] = v[-1]
    covered = ~np.isnan(values)
    n = covered.sum(axis=0)  # (T,)
    total = np.where(covered, values, 0.0).sum(axis=0)
    mean = np.divide(total, n, out=np.full(grid.size, np.nan), where=n > 0)
    sq = np.where(covered, (values - mean) ** 2, 0.0).sum(axis=0)
    std = np.sqrt(np.divide(sq, n - DDOF, out=np.full(grid.size, np.nan), where=n > DDOF))
    return Curve(grid, mean, std, n.astype(np.int64))
