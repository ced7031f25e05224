"""The pure-exploration table: per env and method, the env's own count at the end of each run.

The count is the metric ``final_<bins>_visited`` an env's coverage metric logs at a run's end
(``final_cells_visited`` of the Ant Maze, ``final_angle_bins_visited`` of Acrobot, ...), shown per
seed, as mean +- sample std and as IQM with its bootstrap 95% interval over the seeds, beside the
final coverage fraction. :func:`coverage_profiles` draws the sweep's performance profile: per method,
the fraction of runs whose final coverage exceeds each threshold, pooled over envs (stratified).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hx.analysis.aggregate import summarize
from hx.analysis.robust import Profile, performance_profile, profile_figure, stratified_ci
from hx.analysis.table_format import Table, method_sort_key


def count_metric(run) -> str | None:
    """The run's ``final_<bins>_visited`` metric, or None (a run that did not finish)."""
    found = [k for k in run.data.metrics if k.startswith("final_") and k.endswith("_visited")]
    return found[0] if len(found) == 1 else None


def _seed(run) -> int:
    try:
        return int(run.data.tags.get("seed", "0"))
    except ValueError:
        return 0


def _groups(runs: Sequence) -> tuple[dict[tuple[str, str], list], int]:
    """The finished explore runs of continuous envs by (env, method), and how many were unfinished."""
    groups: dict[tuple[str, str], list] = {}
    unfinished = 0
    for run in runs:
        if run.data.tags.get("experiment", "explore") != "explore" or run.data.tags.get("env") == "chain":
            continue
        if count_metric(run) is None or "final_coverage" not in run.data.metrics:
            unfinished += 1
            continue
        groups.setdefault((run.data.tags.get("env", "?"), run.data.tags.get("method", "?")), []).append(run)
    return groups, unfinished


def coverage_profiles(runs: Sequence, taus: np.ndarray | None = None) -> dict[str, Profile]:
    """Per method: the performance profile of final coverage (a fraction, so already normalized),
    each env a stratum of the bootstrap."""
    groups, _ = _groups(runs)
    taus = np.linspace(0.0, 1.0, 101) if taus is None else taus
    by_method: dict[str, list[list[float]]] = {}
    for (_env, method), rs in groups.items():
        by_method.setdefault(method, []).append([r.data.metrics["final_coverage"] for r in rs])
    return {m: performance_profile(by_method[m], taus) for m in sorted(by_method, key=method_sort_key)}


def profile_plot(runs: Sequence, title: str = "Pure exploration: performance profile of final coverage"):
    """The figure of :func:`coverage_profiles` (None when no run finished)."""
    profiles = coverage_profiles(runs)
    if not profiles:
        return None
    envs = sorted({env for env, _ in _groups(runs)[0]})
    return profile_figure(profiles, f"{title}\n(envs: {', '.join(envs)}; bands: stratified bootstrap 95%)",
                          xlabel="final coverage tau")


def exploration(runs: Sequence, source: str = "") -> Table:
    """One row per (env, method) over the finished explore runs among ``runs``."""
    groups, unfinished = _groups(runs)
    header = ["env", "method", "count", "per seed", "mean +- std", "IQM [95% CI]", "coverage mean +- std", "scale"]
    rows, records = [], []
    for env, method in sorted(groups, key=lambda k: (k[0], method_sort_key(k[1]))):
        rs = sorted(groups[env, method], key=_seed)
        key = count_metric(rs[0])
        assert key is not None  # _groups keeps only runs with one
        counts = [r.data.metrics[key] for r in rs]
        stats, coverage = summarize(counts), summarize(r.data.metrics["final_coverage"] for r in rs)
        robust = stratified_ci([counts])
        seeds = ", ".join(f"s{_seed(r)}: {c:g}" for r, c in zip(rs, counts, strict=True))
        scales = ",".join(sorted({r.data.tags.get("scale", "?") for r in rs}))
        rows.append([env, method, key[len("final_"):], seeds, stats.format(2), robust.format(2), coverage.format(3),
                     scales])
        records.append({"env": env, "method": method, "metric": key, "n": stats.n, "mean": stats.mean,
                        "std": stats.std, "iqm": robust.point, "iqm_ci_low": robust.low, "iqm_ci_high": robust.high,
                        "per_seed": seeds, "coverage_mean": coverage.mean, "scale": scales})
    notes = ["Count: the env's own final count (cells of 7, angle bins of 400, ...); mean +- sample std "
             "(ddof=1) over the seeds shown; IQM [stratified bootstrap 95% CI] over the same seeds (with 3 "
             "seeds the IQM is the mean and the interval shows how little 3 seeds pin down)."]
    if source:
        notes.append(f"From {source}.")
    if unfinished:
        notes.append(f"{unfinished} run(s) without a final count (failed or still running) left out.")
    return Table("explore", "Pure exploration: the final count per env and method", header, rows, notes,
                 records or None)
