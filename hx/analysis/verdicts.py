"""A claim's verdict from its runs (docs/statistics.md, "The verdict rule").

Each comparison "A beats B" of a claim (scores signed so that positive is as claimed; for ``reach``,
fewer steps are better) gets the difference of the two series' means with its stratified bootstrap
interval (each series' seeds resampled on their own, 2000 times, percentile 95 %), the exact
one-sided permutation p of both directions and Hedges' g (hx.analysis.significance), and a verdict:

- **holds**: the claimed direction's p < 0.05 and the interval's low end above 0;
- **contradicted**: the other direction's p < 0.05 and the interval's high end below 0;
- **inconclusive** otherwise, and always when a side has fewer than 5 seeds (3 vs 3 has 20
  relabellings, so no one-sided p below 0.05 exists); it then says how many seeds a side would
  detect the observed difference with 80 % power at the measured pooled spread;
- **not measured** when a side has no runs.

A claim is an intersection-union test of its comparisons: it **holds** when every comparison holds
(its p: the largest of theirs), is **contradicted** when every comparison is (its p: the largest of
the other direction's), and is inconclusive otherwise (its p: the smaller of the two). Whatever the
numbers, it is **mixed code** when the runs it compares do not come from one version of the code
(hx.analysis.equivalence). Across the page, :func:`correct` adjusts the claims' p by Holm's method.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hx.analysis.claims import Claim, SeedRow, seed_rows, statistic
from hx.analysis.equivalence import CodeVersion, Record, code_version
from hx.analysis.export import ExportedRun
from hx.analysis.robust import CONFIDENCE, REPS
from hx.analysis.significance import ALPHA, hedges_g, holm, permutation_p, pooled_std, seeds_for_power

HOLDS, CONTRADICTED, INCONCLUSIVE, NOT_MEASURED = "holds", "contradicted", "inconclusive", "not measured"
MIXED_CODE = "mixed code"
AS_CLAIMED, OTHER_WAY = "as claimed", "the other way"
VERDICTS = (HOLDS, CONTRADICTED, INCONCLUSIVE, MIXED_CODE, NOT_MEASURED)
MIN_SEEDS = 5  # fewer a side: inconclusive whatever the numbers
MAX_SEEDS = 30  # a comparison that needs more is not decidable at the claim's scale
NAN = float("nan")


@dataclass
class Comparison:
    """``better`` against ``than``: the difference of means (positive = as claimed) with its interval,
    ``p`` (the claimed direction's one-sided permutation p) and ``p_other`` (the other direction's),
    Hedges' g (positive = as claimed), and for an inconclusive one ``seeds``, the seeds a side for
    80 % power (inf: no finite number); NaN where a value cannot be computed."""

    better: str
    than: str
    n: tuple[int, int]
    difference: float
    low: float
    high: float
    p: float
    p_other: float
    g: float
    verdict: str
    reason: str = ""
    seeds: float = NAN
    spread: float = NAN  # the pooled standard deviation of the two series

    @property
    def measured(self) -> bool:
        return min(self.n) > 0


def difference_interval(a: np.ndarray, b: np.ndarray, reps: int = REPS, confidence: float = CONFIDENCE,
                        seed: int = 0) -> tuple[float, float, float]:
    """mean(a) - mean(b) and its bootstrap percentile interval, each sample resampled on its own."""
    rng = np.random.default_rng(seed)
    da = a[rng.integers(0, a.size, size=(reps, a.size))].mean(axis=1)  # (reps,)
    db = b[rng.integers(0, b.size, size=(reps, b.size))].mean(axis=1)  # (reps,)
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(da - db, [tail, 100 - tail])
    return float(a.mean() - b.mean()), float(low), float(high)


def _decide(a: np.ndarray, b: np.ndarray, p: float, p_other: float, low: float, high: float) -> tuple[str, str]:
    if min(a.size, b.size) < MIN_SEEDS:
        return INCONCLUSIVE, f"{a.size} and {b.size} seeds: a verdict takes {MIN_SEEDS} or more a side"
    if p < ALPHA and low > 0:
        return HOLDS, ""
    if p_other < ALPHA and high < 0:
        return CONTRADICTED, ""
    pick, side = (p, "claimed") if p <= p_other else (p_other, "other")
    if pick >= ALPHA:
        return INCONCLUSIVE, f"p = {pick:.3g} ({side} direction) is not below {ALPHA}"
    return INCONCLUSIVE, "the interval reaches 0"


def compare(claim: Claim, scores: dict[str, np.ndarray], better: str, than: str) -> Comparison:
    """The verdict on ``better`` beating ``than`` from their per-seed scores (module docstring)."""
    a, b = scores.get(better, np.empty(0)), scores.get(than, np.empty(0))
    n = (int(a.size), int(b.size))
    if min(n) == 0:
        return Comparison(better, than, n, NAN, NAN, NAN, NAN, NAN, NAN, NOT_MEASURED,
                          f"no runs of {better if a.size == 0 else than}")
    sign = 1.0 if claim.higher_is_better else -1.0
    a, b = sign * a, sign * b
    diff, low, high = difference_interval(a, b) if min(n) >= 2 else (float(a.mean() - b.mean()), NAN, NAN)
    test = permutation_p(a, b)
    verdict, reason = _decide(a, b, test.greater, test.less, low, high)
    spread = pooled_std(a, b)
    seeds = NAN
    if verdict == INCONCLUSIVE and not math.isnan(spread):
        effect = diff / spread if spread > 0 else (math.inf if diff else 0.0)
        seeds = seeds_for_power(effect)
    return Comparison(better, than, n, diff, low, high, test.greater, test.less, hedges_g(a, b), verdict, reason,
                      seeds, spread)


@dataclass
class Verdict:
    """A claim checked: every series' per-seed scores and runs, the comparisons, the code version of
    the runs compared, the overall verdict with its p (None without one) and, after :func:`correct`,
    Holm's adjusted p."""

    claim: Claim
    scores: dict[str, np.ndarray]
    censored: dict[str, int]
    runs: dict[str, list[ExportedRun]]
    comparisons: list[Comparison]
    verdict: str
    code: CodeVersion
    p: float | None = None
    side: str = ""  # the direction ``p`` is of: "as claimed" or "the other way"
    holm: float | None = None
    per_seed: list[SeedRow] = field(default_factory=list)
    set_aside: int = 0  # runs of its series that are of other code than the claim's pin

    @property
    def survives(self) -> bool:
        """A holds or contradicted verdict whose Holm-adjusted p is below alpha."""
        return self.verdict in (HOLDS, CONTRADICTED) and self.holm is not None and self.holm < ALPHA

    @property
    def undecidable(self) -> list[Comparison]:
        """Of an inconclusive (or mixed-code) claim, the comparisons that would take more than
        MAX_SEEDS seeds a side to decide: the claim is not decidable at its scale."""
        if self.verdict not in (INCONCLUSIVE, MIXED_CODE):
            return []
        return [c for c in self.comparisons if c.seeds > MAX_SEEDS]


def _overall(comparisons: Sequence[Comparison], code: CodeVersion) -> tuple[str, float | None, str]:
    """The claim's verdict, p and the direction of that p, from its comparisons (the
    intersection-union test)."""
    if not all(c.measured for c in comparisons):
        return NOT_MEASURED, None, ""
    if not code.one:
        return MIXED_CODE, None, ""
    p_holds = max(c.p for c in comparisons)
    p_contra = max(c.p_other for c in comparisons)
    verdicts = {c.verdict for c in comparisons}
    if verdicts == {HOLDS}:
        return HOLDS, p_holds, AS_CLAIMED
    if verdicts == {CONTRADICTED}:
        return CONTRADICTED, p_contra, OTHER_WAY
    return (INCONCLUSIVE, p_holds, AS_CLAIMED) if p_holds <= p_contra else (INCONCLUSIVE, p_contra, OTHER_WAY)


def check(claim: Claim, runs: list[ExportedRun], records: Sequence[Record] = ()) -> Verdict:
    """Score every series of ``claim`` on ``runs`` and decide (module docstring); ``records``: the
    equivalence records that may join the commits of the runs it compares."""
    scores, censored, chosen = {}, {}, {}
    for series in claim.series:
        mine = claim.runs_of(series, runs)
        values = [statistic(claim, r) for r in mine]
        chosen[series.label] = mine
        scores[series.label] = np.asarray([v for v, _ in values], dtype=np.float64)
        censored[series.label] = sum(1 for _, c in values if c)
    by_method: dict[str, list[ExportedRun]] = {}
    for label in claim.compared:
        by_method.setdefault(claim.label(label).method, []).extend(chosen[label])
    code = code_version(claim.env, by_method, list(records))
    comparisons = [compare(claim, scores, claim.better, other) for other in claim.than]
    verdict, p, side = _overall(comparisons, code)
    if verdict == MIXED_CODE:  # the numbers are shown, but no comparison of other code has a verdict
        for c in comparisons:
            c.verdict = MIXED_CODE
    return Verdict(claim, scores, censored, chosen, comparisons, verdict, code, p, side, None,
                   seed_rows(claim, runs), claim.set_aside(runs))


def robustness(verdicts: list[Verdict]) -> dict[str, str]:
    """Of every claim scored under more than one protocol: the words for each of its verdicts'
    claims - robust only where every protocol gives the same holds (or contradicted)."""
    groups: dict[str, list[Verdict]] = {}
    for v in verdicts:
        groups.setdefault(v.claim.protocol_of or v.claim.id, []).append(v)
    words = {}
    for group in groups.values():
        if len(group) < 2:
            continue
        found = {v.verdict for v in group}
        each = ", ".join(f"{v.claim.protocol}: {v.verdict}" for v in group)
        if len(found) == 1 and found <= {HOLDS, CONTRADICTED}:
            text = f"**robust** across protocols ({each})"
        else:
            text = f"**not robust**: the protocols do not agree ({each})" if len(found) > 1 else \
                f"no verdict to be robust ({each})"
        for v in group:
            words[v.claim.id] = text
    return words


def correct(verdicts: list[Verdict]) -> None:
    """Holm's adjusted p over every claim of the page that has a p, set on each (``holm``)."""
    tested = [v for v in verdicts if v.p is not None]
    for v, adjusted in zip(tested, holm([v.p for v in tested if v.p is not None]), strict=True):
        v.holm = adjusted
