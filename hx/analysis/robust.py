"""Statistics for few seeds, as the field now reports them (Agarwal et al., NeurIPS 2021, "Deep RL at
the Edge of the Statistical Precipice"; their ``rliable`` library): the interquartile mean (IQM), a
stratified bootstrap 95% confidence interval over runs, and performance profiles.

- IQM: the mean of the middle 50% of the scores, i.e. the mean after cutting ``int(0.25 n)`` scores
  from each end (scipy's ``trim_mean(x, 0.25)``, which rliable uses). With 3 seeds nothing is cut and
  the IQM is the mean; the interval is what says how little 3 seeds pin down.
- Stratified bootstrap: each resample draws, within every task (env, cell, ...), as many runs as that
  task has, with replacement, and computes the statistic over the pooled draw; the interval is the
  2.5th and 97.5th percentiles over ``reps`` resamples (percentile method, as rliable's default).
  One task: the ordinary bootstrap over its seeds.
- Performance profile: for each threshold tau, the fraction of runs (pooled over tasks) whose
  normalized score exceeds tau, with a stratified-bootstrap band.

Numpy only (hx's core install has no scipy); the resampling is batched, not a Python loop per draw.
"""
from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hx.analysis.aggregate import number_format

REPS = 2000
CONFIDENCE = 0.95
TRIM = 0.25


def iqm(scores: np.ndarray, axis: int = -1) -> np.ndarray:
    """Interquartile mean along ``axis``: sort, cut ``int(0.25 n)`` from each end, average the rest."""
    x = np.sort(np.asarray(scores, dtype=np.float64), axis=axis)
    n = x.shape[axis]
    cut = int(TRIM * n)
    kept = np.take(x, np.arange(cut, n - cut), axis=axis)
    return kept.mean(axis=axis)


@dataclass(frozen=True)
class Interval:
    """A point estimate and its bootstrap confidence interval over ``n`` runs."""

    point: float
    low: float
    high: float
    n: int

    def format(self, digits: int | None = None) -> str:
        if self.n == 0:
            return "no runs"
        fmt = number_format(self.point, digits)
        if self.n == 1 or math.isnan(self.low):
            return f"{fmt(self.point)} (n={self.n})"
        return f"{fmt(self.point)} [{fmt(self.low)}, {fmt(self.high)}]"


def _resample(tasks: Sequence[np.ndarray], reps: int, rng: np.random.Generator) -> np.ndarray:
    """(reps, total runs): each row draws every task's runs with replacement from that task alone."""
    parts = []
    for scores in tasks:
        idx = rng.integers(0, scores.size, size=(reps, scores.size))
        parts.append(scores[idx])
    return np.concatenate(parts, axis=1)


def stratified_ci(tasks: Sequence[Sequence[float]] | Mapping[object, Sequence[float]],
                  statistic: Callable[[np.ndarray], np.ndarray] = iqm, reps: int = REPS,
                  confidence: float = CONFIDENCE, seed: int = 0) -> Interval:
    """``statistic`` over all runs pooled, with its stratified-bootstrap percentile interval.

    Args:
        tasks: per task, its runs' scores (NaNs dropped; empty tasks ignored).
        statistic: maps (..., runs) to (...) along the last axis (default: :func:`iqm`).
        reps: bootstrap resamples; seed: their generator's seed (the interval is reproducible).
    """
    groups = list(tasks.values()) if isinstance(tasks, Mapping) else list(tasks)
    arrays = [a[~np.isnan(a)] for a in (np.asarray(g, dtype=np.float64).ravel() for g in groups)]
    arrays = [a for a in arrays if a.size]
    n = sum(a.size for a in arrays)
    if n == 0:
        return Interval(float("nan"), float("nan"), float("nan"), 0)
    point = float(statistic(np.concatenate(arrays)))
    if n == 1:
        return Interval(point, float("nan"), float("nan"), 1)
    draws = statistic(_resample(arrays, reps, np.random.default_rng(seed)))  # (reps,)
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(draws, [tail, 100 - tail])
    return Interval(point, float(low), float(high), n)


@dataclass(frozen=True)
class Profile:
    """A performance profile: for each threshold, the fraction of runs above it, with a band."""

    taus: np.ndarray   # (T,)
    fraction: np.ndarray  # (T,)
    low: np.ndarray    # (T,)
    high: np.ndarray   # (T,)
    n: int


def performance_profile(tasks: Sequence[Sequence[float]], taus: np.ndarray, reps: int = REPS,
                        confidence: float = CONFIDENCE, seed: int = 0) -> Profile:
    """Fraction of runs (pooled over ``tasks``) with normalized score > tau, for every tau, and its
    stratified-bootstrap percentile band."""
    taus = np.asarray(taus, dtype=np.float64)
    arrays = [a[~np.isnan(a)] for a in (np.asarray(g, dtype=np.float64).ravel() for g in tasks)]
    arrays = [a for a in arrays if a.size]
    if not arrays:
        nan = np.full(taus.shape, np.nan)
        return Profile(taus, nan, nan, nan, 0)
    pooled = np.concatenate(arrays)
    fraction = (pooled[:, None] > taus[None, :]).mean(axis=0)
    draws = _resample(arrays, reps, np.random.default_rng(seed))  # (reps, runs)
    boot = (draws[:, :, None] > taus[None, None, :]).mean(axis=1)  # (reps, T)
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(boot, [tail, 100 - tail], axis=0)
    return Profile(taus, fraction, low, high, int(pooled.size))


def profile_figure(profiles: Mapping[str, Profile], title: str, xlabel: str = "normalized score tau"):
    """One line per method (fraction of runs with score > tau) and its shaded band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for name, p in profiles.items():
        line, = ax.plot(p.taus, p.fraction, label=f"{name} (n={p.n})")
        ax.fill_between(p.taus, p.low, p.high, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction of runs with score > tau")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


# Below 5 seeds the percentile bootstrap's 95% interval of the IQM is exactly the lowest to the highest
# seed: a resample whose middle half is all the lowest seed has probability 1/4 at n=2, 1/27 at n=3 and
# 13/256 at n=4, each above the 2.5% tail (at n=5: 21/3125). It says nothing the per-seed values do not.
MIN_SEEDS_FOR_INTERVAL = 5


def iqm_cell(tasks: Sequence[Sequence[float]], digits: int = 2) -> tuple[str, dict]:
    """The IQM of the runs of ``tasks`` (per stratum, e.g. env, its runs' scores) as a cell, and its
    CSV fields: with its stratified bootstrap 95% interval when every stratum has
    MIN_SEEDS_FOR_INTERVAL runs, else the IQM alone (below 4 runs it is the mean)."""
    robust = stratified_ci(tasks)
    if tasks and min(len(t) for t in tasks) >= MIN_SEEDS_FOR_INTERVAL:
        return robust.format(digits), {"iqm": robust.point, "iqm_ci_low": robust.low, "iqm_ci_high": robust.high}
    return f"{number_format(robust.point, digits)(robust.point)} (n={robust.n}, no interval)", {
        "iqm": robust.point, "iqm_ci_low": "", "iqm_ci_high": ""}
