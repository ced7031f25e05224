"""The pure-exploration table: per env, method and setting, the env's own count at the end of each run.

The count is the metric ``final_<bins>_visited`` an env's coverage metric logs at a run's end
(``final_cells_visited`` of the Ant Maze, ``final_angle_bins_visited`` of Acrobot, ...), shown per
seed, as mean +- sample std and, from :data:`MIN_SEEDS_FOR_INTERVAL` seeds, as IQM with its
bootstrap 95% interval over the seeds, beside the final coverage fraction. A method's runs that
differ in a setting (an override such as ``reward.space``; hx.analysis.settings) are separate rows,
never seeds of one. :func:`coverage_profiles` draws the sweep's performance profile: per method and
setting, the fraction of runs whose final coverage exceeds each threshold, pooled over envs
(stratified).
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hx.analysis import settings
from hx.analysis.aggregate import summarize
from hx.analysis.robust import MIN_SEEDS_FOR_INTERVAL, Profile, iqm_cell, performance_profile, profile_figure
from hx.analysis.table_format import Table, method_sort_key

Key = tuple[str, str, settings.Setting]  # (env, method, setting)


def count_metric(run) -> str | None:
    """The run's ``final_<bins>_visited`` metric, or None (a run that did not finish)."""
    found = [k for k in run.data.metrics if k.startswith("final_") and k.endswith("_visited")]
    return found[0] if len(found) == 1 else None


def _seed(run) -> int:
    try:
        return int(run.data.tags.get("seed", "0"))
    except ValueError:
        return 0


def _finished(runs: Sequence) -> tuple[dict[tuple[str, str], list], int]:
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


def groups(runs: Sequence,
           setting_keys: Sequence[str] | None = None) -> tuple[dict[Key, list], int, dict[str, list[str]]]:
    """The finished explore runs by (env, method, setting) in table order, how many were unfinished,
    and (with ``setting_keys``) the settings left pooled (hx.analysis.settings.pooled)."""
    found, unfinished = _finished(runs)
    out: dict[Key, list] = {}
    pooled: dict[str, list[str]] = {}
    for env, method in sorted(found, key=lambda k: (k[0], method_sort_key(k[1]))):
        for setting, rs in settings.split(found[env, method], setting_keys).items():
            out[env, method, setting] = rs
        if setting_keys is not None:
            for key, values in settings.pooled(found[env, method], setting_keys).items():
                pooled[key] = sorted(set(pooled.get(key, [])) | set(values))
    return out, unfinished, pooled


def name(method: str, setting: settings.Setting) -> str:
    """``disagreement``, or ``disagreement reward.space=output`` when the method's runs differ."""
    return f"{method} {setting.label}" if setting.label else method


def coverage_profiles(runs: Sequence, taus: np.ndarray | None = None,
                      setting_keys: Sequence[str] | None = None) -> dict[str, Profile]:
    """Per method and setting: the performance profile of final coverage (a fraction, so already
    normalized), each env a stratum of the bootstrap."""
    found, _, _ = groups(runs, setting_keys)
    taus = np.linspace(0.0, 1.0, 101) if taus is None else taus
    by_name: dict[str, list[list[float]]] = {}
    for (_env, method, setting), rs in found.items():
        by_name.setdefault(name(method, setting), []).append([r.data.metrics["final_coverage"] for r in rs])
    order = sorted(by_name, key=lambda n: (method_sort_key(n.split(" ", 1)[0]), n))
    return {n: performance_profile(by_name[n], taus) for n in order}


def profile_plot(runs: Sequence, title: str = "Pure exploration: performance profile of final coverage",
                 setting_keys: Sequence[str] | None = None):
    """The figure of :func:`coverage_profiles` (None when no run finished)."""
    profiles = coverage_profiles(runs, setting_keys=setting_keys)
    if not profiles:
        return None
    envs = sorted({env for env, _, _ in groups(runs, setting_keys)[0]})
    return profile_figure(profiles, f"{title}\n(envs: {', '.join(envs)}; bands: stratified bootstrap 95%)",
                          xlabel="final coverage tau")


def _notes(ns: list[int], source: str, unfinished: int, pooled: dict[str, list[str]]) -> list[str]:
    notes = ["Count: the env's own final count (cells of 7, angle bins of 400, ...); mean +- sample std "
             "(ddof=1) over the seeds shown. A method's runs that differ in a setting (an override other "
             "than the seed) are separate rows, labelled by it."]
    if any(n >= MIN_SEEDS_FOR_INTERVAL for n in ns):
        notes.append("IQM [stratified bootstrap 95% CI] over the seeds of a row.")
    if any(1 < n < MIN_SEEDS_FOR_INTERVAL for n in ns):
        notes.append(f"IQM without an interval below {MIN_SEEDS_FOR_INTERVAL} seeds: there the bootstrap's 95% "
                     "interval is exactly the lowest to the highest seed, which the per-seed column shows.")
    for key, values in pooled.items():
        notes.append(f"Pooled as seeds, as --by asked: {key} = {', '.join(values)}.")
    if source:
        notes.append(f"From {source}.")
    if unfinished:
        notes.append(f"{unfinished} run(s) without a final count (failed or still running) left out.")
    return notes


def exploration(runs: Sequence, source: str = "", setting_keys: Sequence[str] | None = None) -> Table:
    """One row per (env, method, setting) over the finished explore runs among ``runs``; ``setting_keys``:
    the settings to group by (default: every one that differs among a method's runs)."""
    found, unfinished, pooled = groups(runs, setting_keys)
    labelled = any(setting.label for _, _, setting in found)
    header = ["env", "method", *(["setting"] if labelled else []), "count", "per seed", "mean +- std",
              "IQM [95% CI]", "coverage mean +- std", "scale"]
    rows, records = [], []
    for (env, method, setting), group in found.items():
        rs = sorted(group, key=_seed)
        key = count_metric(rs[0])
        assert key is not None  # _finished keeps only runs with one
        counts = [r.data.metrics[key] for r in rs]
        stats, coverage = summarize(counts), summarize(r.data.metrics["final_coverage"] for r in rs)
        iqm_text, iqm_fields = iqm_cell([counts])
        seeds = ", ".join(f"s{_seed(r)}: {c:g}" for r, c in zip(rs, counts, strict=True))
        scales = ",".join(sorted({r.data.tags.get("scale", "?") for r in rs}))
        rows.append([env, method, *([setting.label or "-"] if labelled else []), key[len("final_"):], seeds,
                     stats.format(2), iqm_text, coverage.format(3), scales])
        records.append({"env": env, "method": method, "setting": setting.label, "metric": key, "n": stats.n,
                        "mean": stats.mean, "std": stats.std, **iqm_fields, "per_seed": seeds,
                        "coverage_mean": coverage.mean, "scale": scales})
    notes = _notes([r["n"] for r in records], source, unfinished, pooled)
    return Table("explore", "Pure exploration: the final count per env, method and setting", header, rows, notes,
                 records or None)
