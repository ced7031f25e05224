"""The supplement's claims as data, and hx's verdict on each from its runs.

A claim (an entry of ``studies/claims.yaml``) names its source in the supplement, the runs it reads
(env, scale, and per series the method and the overrides its runs carry - exactly those: a run with
one more, an ablation, belongs to no series), a metric and a
per-run statistic of its curve, and a comparison:

- ``better: A, than: B`` - series A beats series B;
- ``best: A, over: [B, C]`` - A beats each of the others.

A claim may also list ``ablations: {label: [override, ...]}``: runs of its series that carry those
overrides as well. They never enter the verdict; the page shows their statistic per seed below the
defaults' (:func:`seed_rows`), so that an explanation of a verdict reads from runs, not prose.

The per-run statistics (:func:`statistic`):

- ``auc``: the area under the metric's curve over the run's steps, divided by the budget (the last
  step) and by the metric's ``maximum``, so a run at the maximum from its first step scores 1. The
  curve is taken as 0 at step 0 and is linear between logged points (trapezoids).
- ``reach``: the first logged step at which the metric is at least ``level`` x ``maximum``; a run
  that never gets there counts as its budget (a lower bound on the true step: said in the report).
  Lower is better.
- ``final``: the last logged value.

A comparison's verdict comes from the stratified bootstrap of the difference of the two series'
means (each series' seeds resampled on their own, 2000 times, percentile 95 % interval): **holds**
when the whole interval is on the claimed side of 0, **contradicted** when it is on the other side,
**inconclusive** otherwise - and also when a series has fewer than two seeds; **not measured** when
a series has no runs at all.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hx.analysis.export import ExportedRun, setting_overrides
from hx.analysis.robust import CONFIDENCE, REPS

STATISTICS = ("auc", "reach", "final")
HOLDS, CONTRADICTED, INCONCLUSIVE, NOT_MEASURED = "holds", "contradicted", "inconclusive", "not measured"


@dataclass(frozen=True)
class Series:
    """The runs one line of a claim's figure stands for: a method, and overrides they must carry."""

    label: str
    method: str
    where: tuple[str, ...] = ()

    def matches(self, run: ExportedRun) -> bool:
        """The run is this series': its method, and exactly the series' overrides beyond env, method,
        seed and scale (an ablation run with one more override is another experiment)."""
        return run.method == self.method and setting_overrides(run) == set(self.where)


@dataclass
class Claim:
    """One claim of the registry (module docstring)."""

    id: str
    source: str
    says: str
    env: str
    metric: str
    statistic: str
    series: list[Series]
    better: str
    than: list[str]
    scale: str = "small"
    level: float = 0.9
    maximum: float = 1.0
    xlabel: str = "environment steps"
    context: list[str] = field(default_factory=list)
    published: dict[str, str] = field(default_factory=dict)
    notes: str = ""
    ablations: dict[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def higher_is_better(self) -> bool:
        return self.statistic != "reach"

    def runs_of(self, series: Series, runs: list[ExportedRun]) -> list[ExportedRun]:
        """The runs of one series: this claim's env and scale, the series' method and overrides."""
        return [r for r in runs if r.identity.get("env") == self.env and r.identity.get("scale") == self.scale
                and series.matches(r) and self.metric in r.metrics]

    def label(self, name: str) -> Series:
        for s in self.series:
            if s.label == name:
                return s
        raise KeyError(f"claim {self.id}: no series {name!r}; it has {[s.label for s in self.series]}")


def _claim(spec: dict[str, Any]) -> Claim:
    for key in ("id", "source", "says", "env", "metric", "statistic"):
        if key not in spec:
            raise ValueError(f"claim {spec.get('id', '?')}: key {key!r} is missing")
    if spec["statistic"] not in STATISTICS:
        raise ValueError(f"claim {spec['id']}: statistic={spec['statistic']!r} is not allowed: expected "
                         f"one of {list(STATISTICS)}")
    if "best" in spec:
        better, than = spec["best"], list(spec["over"])
    elif "better" in spec:
        better, than = spec["better"], [spec["than"]] if isinstance(spec["than"], str) else list(spec["than"])
    else:
        raise ValueError(f"claim {spec['id']}: expected a comparison, 'better: A, than: B' or 'best: A, over: [B, C]'")
    given = spec.get("series") or {}
    series = [Series(label, str(sel["method"]), tuple(sel.get("where", []))) for label, sel in given.items()]
    named = {s.label for s in series}
    for label in [better, *than, *spec.get("context", [])]:
        if label not in named:  # a bare method name is a series of its own
            series.append(Series(label, label))
            named.add(label)
    ablations = spec.get("ablations") or {}
    if not isinstance(ablations, dict) or not all(isinstance(v, list) and v for v in ablations.values()):
        raise ValueError(f"claim {spec['id']}: ablations={ablations!r} is not allowed: expected a mapping of "
                         f"label to a non-empty list of overrides")
    keys = ("scale", "level", "maximum", "xlabel", "notes")
    return Claim(id=spec["id"], source=spec["source"], says=spec["says"], env=spec["env"], metric=spec["metric"],
                 statistic=spec["statistic"], series=series, better=better, than=than,
                 context=list(spec.get("context", [])), published=dict(spec.get("published", {})),
                 ablations={str(k): tuple(str(o) for o in v) for k, v in ablations.items()},
                 **{k: spec[k] for k in keys if k in spec})


def load_claims(path: Path) -> list[Claim]:
    """The ``claims:`` list of a study file."""
    spec = yaml.safe_load(Path(path).read_text())
    claims = [_claim(c) for c in spec.get("claims", [])]
    ids = [c.id for c in claims]
    doubled = sorted({i for i in ids if ids.count(i) > 1})
    if doubled:
        raise ValueError(f"{path}: claim ids used twice: {doubled}")
    return claims


def statistic(claim: Claim, run: ExportedRun) -> tuple[float, bool]:
    """The claim's statistic of one run, and whether it is censored (a ``reach`` never reached)."""
    steps, values = (np.asarray(v, dtype=np.float64) for v in run.curve(claim.metric))
    if claim.statistic == "final":
        return float(values[-1]), False
    if claim.statistic == "reach":
        hit = np.nonzero(values >= claim.level * claim.maximum - 1e-12)[0]
        return (float(steps[hit[0]]), False) if hit.size else (float(steps[-1]), True)
    if steps[0] > 0:  # the curve starts at 0 at step 0
        steps, values = np.concatenate([[0.0], steps]), np.concatenate([[0.0], values])
    area = float(np.sum((steps[1:] - steps[:-1]) * (values[1:] + values[:-1]) / 2))
    return area / (steps[-1] * claim.maximum), False


@dataclass
class Comparison:
    """The claimed side's difference of means (positive = as claimed) with its interval, and the verdict."""

    better: str
    than: str
    difference: float
    low: float
    high: float
    verdict: str
    reason: str = ""


def difference_interval(a: np.ndarray, b: np.ndarray, reps: int = REPS, confidence: float = CONFIDENCE,
                        seed: int = 0) -> tuple[float, float, float]:
    """mean(a) - mean(b) and its bootstrap percentile interval, each sample resampled on its own."""
    rng = np.random.default_rng(seed)
    da = a[rng.integers(0, a.size, size=(reps, a.size))].mean(axis=1)  # (reps,)
    db = b[rng.integers(0, b.size, size=(reps, b.size))].mean(axis=1)  # (reps,)
    tail = (1 - confidence) / 2 * 100
    low, high = np.percentile(da - db, [tail, 100 - tail])
    return float(a.mean() - b.mean()), float(low), float(high)


def compare(claim: Claim, scores: dict[str, np.ndarray], better: str, than: str) -> Comparison:
    """The verdict on ``better`` beating ``than`` from their per-seed scores."""
    a, b = scores.get(better, np.empty(0)), scores.get(than, np.empty(0))
    if a.size < 2 or b.size < 2:
        verdict = NOT_MEASURED if min(a.size, b.size) == 0 else INCONCLUSIVE
        return Comparison(better, than, float("nan"), float("nan"), float("nan"), verdict,
                          f"seeds: {better} {a.size}, {than} {b.size} (2 or more each needed)")
    sign = 1.0 if claim.higher_is_better else -1.0
    diff, low, high = difference_interval(sign * a, sign * b)
    if low > 0:
        verdict = HOLDS
    elif high < 0:
        verdict = CONTRADICTED
    else:
        verdict = INCONCLUSIVE
    return Comparison(better, than, diff, low, high, verdict)


@dataclass
class SeedRow:
    """One series under one setting (``defaults`` or an ablation's label): its statistic per seed, and
    the seeds whose run never reached a ``reach`` claim's level (their value is the run's budget)."""

    setting: str
    overrides: tuple[str, ...]
    series: str
    per_seed: dict[int, float]
    never: frozenset[int] = frozenset()


def seed_rows(claim: Claim, runs: list[ExportedRun]) -> list[SeedRow]:
    """The claim's statistic per seed: every series with runs under the defaults (what the verdict
    compares), then every series with runs under each of the claim's ablations (which it does not)."""
    def row(setting: str, extra: tuple[str, ...], series: Series) -> SeedRow:
        variant = Series(series.label, series.method, series.where + extra)
        scored = {int(r.seed): statistic(claim, r) for r in claim.runs_of(variant, runs)}
        return SeedRow(setting, extra, series.label, {seed: v for seed, (v, _) in scored.items()},
                       frozenset(seed for seed, (_, never) in scored.items() if never))

    rows = [row("defaults", (), s) for s in claim.series]
    rows += [row(label, extra, s) for label, extra in claim.ablations.items() for s in claim.series]
    return [r for r in rows if r.per_seed]


@dataclass
class Verdict:
    """A claim checked: every series' per-seed scores, the comparisons, the overall verdict."""

    claim: Claim
    scores: dict[str, np.ndarray]
    censored: dict[str, int]
    runs: dict[str, list[ExportedRun]]
    comparisons: list[Comparison]
    verdict: str
    per_seed: list[SeedRow] = field(default_factory=list)


def check(claim: Claim, runs: list[ExportedRun]) -> Verdict:
    """Score every series of ``claim`` on ``runs`` and decide: holds when every comparison holds,
    contradicted when any is contradicted, not measured when any lacks runs, else inconclusive."""
    scores, censored, chosen = {}, {}, {}
    for series in claim.series:
        mine = claim.runs_of(series, runs)
        values = [statistic(claim, r) for r in mine]
        chosen[series.label] = mine
        scores[series.label] = np.asarray([v for v, _ in values], dtype=np.float64)
        censored[series.label] = sum(1 for _, c in values if c)
    comparisons = [compare(claim, scores, claim.better, other) for other in claim.than]
    verdicts = {c.verdict for c in comparisons}
    if CONTRADICTED in verdicts:
        overall = CONTRADICTED
    elif NOT_MEASURED in verdicts:
        overall = NOT_MEASURED
    else:
        overall = HOLDS if verdicts == {HOLDS} else INCONCLUSIVE
    return Verdict(claim, scores, censored, chosen, comparisons, overall, seed_rows(claim, runs))
