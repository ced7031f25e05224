"""The supplement's claims as data, and the per-run statistic each of them compares.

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
- ``final_mean``: the mean of the last ``last`` logged values (a claim key, 5 by default): for a
  transfer's evaluations, logged every 5k steps, the last 20k steps of the run.

A claim may say ``budget: "100k of 1M steps"`` where its runs are shorter than the supplement's; the
page labels it "below the claim's budget" with those words.

A claim may be scored under more than one protocol: ``protocols: {label: {overrides: [...], series:
[...]}}`` adds, after the claim itself (its runs follow hx's defaults, the published procedure), the
same claim with id ``<id>@<label>`` whose named series carry those overrides too (the fair protocol of
the A.2 claims: ``policy/reward_norm=return_std`` on every method with an intrinsic reward). The page
calls a claim robust only where its protocols agree.

``code: <commit>`` (at the top of the file, or per claim; null: none) pins the claims to one version of
the code: only clean runs of that commit count, and the page says how many others it set aside.

The verdict on a claim's runs is :mod:`hx.analysis.verdicts`' (the permutation test, the bootstrap
interval, one code version, Holm's correction over the page).
"""
from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hx.analysis.export import ExportedRun, setting_overrides

STATISTICS = ("auc", "reach", "final", "final_mean")
LAST = 5  # final_mean: the evaluations averaged, unless a claim says `last:`
FAITHFUL = "faithful"  # the protocol of a claim's own runs: hx's defaults, the published procedure
HEX = re.compile(r"[0-9a-f]{7,40}")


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
    last: int = LAST
    budget: str = ""
    code: str | None = None  # a commit (7+ hex): only runs of that code count; None: every run
    protocol: str = FAITHFUL  # the protocol its runs follow (``protocols:``); FAITHFUL: the defaults
    protocol_of: str = ""  # the id of the claim this one scores under another protocol

    def of_code(self, run: ExportedRun) -> bool:
        """The run is of the claim's pinned code (always, without a pin): that commit, clean."""
        commit = str(run.identity.get("git_commit", ""))
        return self.code is None or (commit.startswith(self.code) and not commit.endswith("-dirty"))

    @property
    def compared(self) -> list[str]:
        """The series its verdict compares, the claimed best first (the others are context)."""
        return [self.better, *self.than]

    @property
    def higher_is_better(self) -> bool:
        return self.statistic != "reach"

    def runs_of(self, series: Series, runs: list[ExportedRun], *, any_code: bool = False) -> list[ExportedRun]:
        """The runs of one series: this claim's env and scale, the series' method and overrides, and
        the claim's code (``any_code``: whatever their code)."""
        return [r for r in runs if r.identity.get("env") == self.env and r.identity.get("scale") == self.scale
                and series.matches(r) and self.metric in r.metrics and (any_code or self.of_code(r))]

    def set_aside(self, runs: list[ExportedRun]) -> int:
        """How many runs of the claim's series are of other code than its pin (not counted)."""
        return sum(len(self.runs_of(s, runs, any_code=True)) - len(self.runs_of(s, runs)) for s in self.series)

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
    _check_options(spec)
    keys = ("scale", "level", "maximum", "xlabel", "notes", "last", "budget", "code")
    return Claim(id=spec["id"], source=spec["source"], says=spec["says"], env=spec["env"], metric=spec["metric"],
                 statistic=spec["statistic"], series=series, better=better, than=than,
                 context=list(spec.get("context", [])), published=dict(spec.get("published", {})),
                 ablations={str(k): tuple(str(o) for o in v) for k, v in ablations.items()},
                 **{k: spec[k] for k in keys if k in spec})


def _check_options(spec: dict[str, Any]) -> None:
    """``last`` (final_mean's evaluations) and ``budget`` (the page's label), where given."""
    if "last" in spec:
        last = spec["last"]
        if spec["statistic"] != "final_mean":
            raise ValueError(f"claim {spec['id']}: last={last!r} is read only by statistic final_mean, "
                             f"not {spec['statistic']!r}")
        if isinstance(last, bool) or not isinstance(last, int) or last < 1:
            raise ValueError(f"claim {spec['id']}: last={last!r} is not allowed: expected an integer >= 1")
    if "code" in spec and spec["code"] is not None and not HEX.fullmatch(str(spec["code"])):
        raise ValueError(f"claim {spec['id']}: code={spec['code']!r} is not allowed: expected a commit of 7 to 40 "
                         "hex digits, or null for runs of any code")
    if "budget" in spec and not (isinstance(spec["budget"], str) and spec["budget"].strip()):
        raise ValueError(f"claim {spec['id']}: budget={spec['budget']!r} is not allowed: expected a phrase "
                         "such as '100k of 1M steps'")


def _protocols(spec: dict[str, Any], claim: Claim) -> list[Claim]:
    """The claim once more under each of its ``protocols:`` (module docstring): the protocol's
    overrides added to the series it names, the same comparison, no ablations."""
    given = spec.get("protocols") or {}
    if not isinstance(given, dict):
        raise ValueError(f"claim {claim.id}: protocols={given!r} is not allowed: expected a mapping of label to "
                         "{overrides: [...], series: [...]}")
    out = []
    for label, proto in given.items():
        overrides, names = (proto or {}).get("overrides"), (proto or {}).get("series")
        if not (isinstance(overrides, list) and overrides and isinstance(names, list) and names):
            raise ValueError(f"claim {claim.id}: protocols.{label}={proto!r} is not allowed: expected non-empty "
                             "lists 'overrides' and 'series'")
        for name in names:
            claim.label(name)  # a KeyError naming the claim's series for a misspelled one
        series = [dataclasses.replace(s, where=s.where + tuple(str(o) for o in overrides)) if s.label in names
                  else s for s in claim.series]
        out.append(dataclasses.replace(claim, id=f"{claim.id}@{label}", series=series, ablations={},
                                       notes=str(proto.get("notes", "")), protocol=str(label), protocol_of=claim.id))
    return out


def load_claims(path: Path) -> list[Claim]:
    """The ``claims:`` list of a study file, each claim followed by its other protocols'; a top-level
    ``code:`` pins every claim that does not set its own."""
    spec = yaml.safe_load(Path(path).read_text())
    pinned = spec.get("code")
    claims = []
    for c in spec.get("claims", []):
        one = _claim({"code": pinned, **c})
        claims += [one, *_protocols(c, one)]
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
    if claim.statistic == "final_mean":
        if values.size < claim.last:
            raise ValueError(f"claim {claim.id}: run {run.job} logged {values.size} values of {claim.metric}; "
                             f"final_mean with last={claim.last} needs {claim.last} or more")
        return float(values[-claim.last:].mean()), False
    if claim.statistic == "reach":
        hit = np.nonzero(values >= claim.level * claim.maximum - 1e-12)[0]
        return (float(steps[hit[0]]), False) if hit.size else (float(steps[-1]), True)
    if steps[0] > 0:  # the curve starts at 0 at step 0
        steps, values = np.concatenate([[0.0], steps]), np.concatenate([[0.0], values])
    area = float(np.sum((steps[1:] - steps[:-1]) * (values[1:] + values[:-1]) / 2))
    return area / (steps[-1] * claim.maximum), False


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
