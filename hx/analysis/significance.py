"""The tests behind a claim's verdict (docs/statistics.md, "The verdict rule"): numpy and the standard
library only (hx's core install has no scipy), every figure deterministic.

- :func:`permutation_p`: the one-sided permutation test of a difference of means, exact over all
  C(n+m, n) relabellings up to :data:`EXACT_LIMIT` of them, else a seeded Monte Carlo of
  :data:`MONTE_CARLO` relabellings with p = (1 + #as extreme) / (1 + N).
- :func:`hedges_g`: the standardized difference with Hedges' exact small-sample correction.
- :func:`seeds_for_power`: the seeds a side at which a one-sided test at alpha detects a given
  standardized difference with a given power (the normal approximation with Guenther's correction).
- :func:`holm`: Holm's step-down adjusted p-values.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from itertools import combinations
from statistics import NormalDist

import numpy as np

ALPHA = 0.05
POWER = 0.8
EXACT_LIMIT = 200_000  # more relabellings than this: a Monte Carlo of MONTE_CARLO of them
MONTE_CARLO = 20_000


@dataclass(frozen=True)
class Permutation:
    """One-sided p-values of mean(a) - mean(b): ``greater`` for a > b, ``less`` for a < b; ``count``
    relabellings, all of them when ``exact``."""

    greater: float
    less: float
    count: int
    exact: bool


@lru_cache(maxsize=8)
def _exact_splits(n: int, m: int) -> np.ndarray:
    """(C(n+m, n), n): the indices of the pooled values that go to the first sample, every split."""
    first = np.array(list(combinations(range(n + m), n)), dtype=np.int16).reshape(-1, n)
    first.flags.writeable = False
    return first


def _splits(n: int, m: int, seed: int) -> tuple[np.ndarray, bool]:
    """(N, n): the pooled values' indices that go to the first sample: every split when there are at
    most EXACT_LIMIT of them (exact), else MONTE_CARLO seeded random ones."""
    if math.comb(n + m, n) <= EXACT_LIMIT:
        return _exact_splits(n, m), True
    keys = np.random.default_rng(seed).random((MONTE_CARLO, n + m))  # (N, n+m)
    return np.argsort(keys, axis=1)[:, :n], False  # a uniformly random n-subset per row


def permutation_p(a: np.ndarray, b: np.ndarray, seed: int = 0) -> Permutation:
    """The permutation test of mean(a) - mean(b), both directions at once.

    With n and m fixed, the difference of means orders relabellings as the first sample's sum does,
    so the sums are compared (with a tolerance of 1e-9 of the values' scale, so that the observed
    labelling always counts as being as extreme as itself).
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.size == 0 or b.size == 0:
        raise ValueError(f"permutation_p: samples of sizes {a.size} and {b.size}: expected at least one value each")
    pooled = np.concatenate([a, b])  # (n+m,)
    first, exact = _splits(a.size, b.size, seed)  # (N, n)
    sums = pooled[first].sum(axis=1)  # (N,)
    tol = 1e-9 * max(1.0, float(np.abs(pooled).max())) * pooled.size
    observed = float(a.sum())
    greater = int(np.count_nonzero(sums >= observed - tol))
    less = int(np.count_nonzero(sums <= observed + tol))
    if exact:
        return Permutation(greater / sums.size, less / sums.size, sums.size, True)
    # the observed labelling is not among the random ones: it is added to both counts
    return Permutation((1 + greater) / (1 + sums.size), (1 + less) / (1 + sums.size), sums.size, False)


def pooled_std(a: np.ndarray, b: np.ndarray) -> float:
    """The pooled standard deviation sqrt(((n-1) s_a^2 + (m-1) s_b^2) / (n+m-2)); NaN below 3 values."""
    n, m = a.size, b.size
    if n + m < 3 or n < 1 or m < 1:
        return float("nan")
    ss = float(((a - a.mean()) ** 2).sum() + ((b - b.mean()) ** 2).sum())
    return math.sqrt(ss / (n + m - 2))


def hedges_correction(df: int) -> float:
    """Hedges' (1981) exact factor J(df) = Gamma(df/2) / (sqrt(df/2) Gamma((df-1)/2)), which makes the
    standardized difference unbiased (J(4) = 0.798, J(8) = 0.903; about 1 - 3 / (4 df - 1))."""
    return math.exp(math.lgamma(df / 2) - math.lgamma((df - 1) / 2)) / math.sqrt(df / 2)


def hedges_g(a: np.ndarray, b: np.ndarray) -> float:
    """(mean(a) - mean(b)) / pooled std, times J(n+m-2); NaN when it is undefined (fewer than 4
    values: J needs 2 degrees of freedom; or no spread and no difference), +-inf for a difference
    with no spread."""
    if a.size + b.size - 2 < 2:
        return float("nan")
    s = pooled_std(a, b)
    diff = float(a.mean() - b.mean()) if a.size and b.size else float("nan")
    if math.isnan(s) or (s == 0 and diff == 0):
        return float("nan")
    if s == 0:
        return math.copysign(math.inf, diff)
    return diff / s * hedges_correction(a.size + b.size - 2)


def seeds_for_power(effect: float, alpha: float = ALPHA, power: float = POWER) -> float:
    """Seeds a side at which a one-sided two-sample test at ``alpha`` detects a difference of
    ``effect`` pooled standard deviations with probability ``power``:

        k = ceil(2 (z_(1-alpha) + z_power)^2 / effect^2 + z_(1-alpha)^2 / 4)

    the normal approximation with Guenther's (1981) correction, which brings it to within one seed
    of the t-test's exact (noncentral t) figure; never below 5, the fewest seeds a verdict takes.
    ``effect`` is taken as its size (either direction); 0 or NaN gives inf.
    """
    effect = abs(effect)
    if math.isnan(effect) or effect == 0:
        return math.inf
    if math.isinf(effect):
        return 5.0
    za, zb = NormalDist().inv_cdf(1 - alpha), NormalDist().inv_cdf(power)
    return float(max(5, math.ceil(2 * (za + zb) ** 2 / effect**2 + za**2 / 4)))


def detectable_effect(seeds: int, alpha: float = ALPHA, power: float = POWER) -> float:
    """The smallest standardized difference :func:`seeds_for_power` gives ``seeds`` a side for (the
    inverse of its formula, before rounding)."""
    za, zb = NormalDist().inv_cdf(1 - alpha), NormalDist().inv_cdf(power)
    return math.sqrt(2 * (za + zb) ** 2 / (seeds - za**2 / 4))


def holm(p: list[float]) -> list[float]:
    """Holm's adjusted p-values, in the order given: sorted ascending, the k-th smallest (from 1) of
    m becomes the running maximum of (m - k + 1) p_(k), capped at 1. A hypothesis is rejected at
    alpha when its adjusted value is below alpha."""
    values = np.asarray(p, dtype=np.float64)  # (m,)
    order = np.argsort(values, kind="stable")
    scaled = np.minimum(1.0, (values.size - np.arange(values.size)) * values[order])
    adjusted = np.empty_like(values)
    adjusted[order] = np.maximum.accumulate(scaled) if values.size else scaled
    return [float(x) for x in adjusted]
