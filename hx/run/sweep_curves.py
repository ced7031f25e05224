"""A sweep's comparison as the parent run's own metrics: per group of jobs, the mean over its seeds.

The jobs of a sweep are grouped as every report groups them: by env and method, then by every other
override that differs among them, seed aside (hx.analysis.settings.split), so that two settings are
never averaged as seeds. Each group's mean curve of its headline metric (:data:`HEADLINES`: a
transfer's ``eval/return``, else ``coverage``, else the chain's ``transitions_explored``) is logged
on the parent run as ``<metric>/<group label>`` (``coverage/ours``, ``coverage/disagreement
reward.space:output``, ``eval/return/sac transfer.warmup:false``): the parent's charts then show one
line per method and setting, and its runs-table columns the last mean.

Only FINISHED jobs count (one per experiment: hx.analysis.export.unique_runs). The curves are logged
when the sweep ends, not as jobs finish: a mean changes with each job, and MLflow keeps every logged
point. A sweep continued later logs again only the points whose mean changed (:func:`log`).
"""
from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hx.run.sweep_spec import mlflow_key

HEADLINES = {"transfer": ("eval/return",), "explore": ("coverage", "transitions_explored")}  # by the job's tag
MAX_POINTS = 500  # steps per curve at most: evenly spaced where the jobs logged more
BATCH = 1000  # metrics per MLflow log_batch call (its limit)


@dataclass(frozen=True)
class GroupCurve:
    """One group's mean curve: ``steps`` (T,) ints, ``mean`` (T,), ``n`` (T,) runs that had the step."""

    key: str  # the parent's metric, ``<metric>/<label>``
    runs: int
    steps: np.ndarray
    mean: np.ndarray
    n: np.ndarray


def headline(runs: Sequence) -> str | None:
    """The metric a group is compared by: the first of its experiment's :data:`HEADLINES` that one of
    ``runs`` logged (any experiment's, for a run without the tag); None when they logged none."""
    kinds = {r.data.tags.get("experiment") for r in runs}
    keys = [k for kind in sorted(kinds, key=str) for k in HEADLINES.get(kind or "", sum(HEADLINES.values(), ()))]
    return next((k for k in keys if any(k in r.data.metrics for r in runs)), None)


def _grid(histories: Sequence[tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """The steps of every history (at most :data:`MAX_POINTS`, evenly spaced integers where more)."""
    steps = np.unique(np.concatenate([s for s, _ in histories]))
    if steps.size > MAX_POINTS:
        steps = np.unique(np.round(np.linspace(steps[0], steps[-1], MAX_POINTS)))
    return steps.astype(np.int64)


def group_curves(client, runs: Sequence) -> list[GroupCurve]:
    """The mean curve of each group of ``runs`` (module docstring), labelled by method, by env where the
    runs span several, and by the setting that tells the group from the others of its method."""
    from hx.analysis import settings
    from hx.analysis.aggregate import group, mean_curve
    from hx.analysis.curves import COVERAGE_KEYS
    from hx.analysis.export import unique_runs
    from hx.analysis.store import metric_history

    kept, _ = unique_runs([r for r in runs if r.info.status == "FINISHED"])
    several_envs = len({r.data.tags.get("env") for r in kept}) > 1
    out = []
    for (env, method), scoped in group(kept, ("env", "method")).items():
        for setting, members in settings.split(scoped).items():
            key = headline(members)
            if key is None:
                continue
            histories = [h for h in (metric_history(client, r.info.run_id, key) for r in members) if len(h[0])]
            if not histories:
                continue
            curve = mean_curve(histories, grid=_grid(histories), hold_last=key in COVERAGE_KEYS)
            shown = curve.n > 0
            label = " ".join(str(part) for part in (method, env if several_envs else "", setting.label) if part)
            out.append(GroupCurve(f"{key}/{mlflow_key(label)}", len(histories), curve.steps[shown].astype(np.int64),
                                  curve.mean[shown], curve.n[shown]))
    return out


def log(client, run_id: str, curves: Sequence[GroupCurve]) -> int:
    """Log ``curves`` on run ``run_id``, skipping each point the run has already with the same value
    (a continued sweep logs only what changed); the number of points logged."""
    from mlflow.entities import Metric

    from hx.analysis.store import metric_history
    from hx.store.tracking import retry_locked

    now = int(time.time() * 1000)
    fresh = []
    for curve in curves:
        before_steps, before_values = metric_history(client, run_id, curve.key)
        before = dict(zip(before_steps.tolist(), before_values.tolist(), strict=True))
        for step, value in zip(curve.steps.tolist(), curve.mean.tolist(), strict=True):
            if step not in before or not np.isclose(before[step], value, rtol=1e-12, atol=0.0):
                fresh.append(Metric(curve.key, float(value), now, int(step)))
    for i in range(0, len(fresh), BATCH):
        retry_locked(client.log_batch, run_id, metrics=fresh[i:i + BATCH])
    return len(fresh)


def log_on_parent(client, parent_id: str, experiment: str) -> list[GroupCurve]:
    """The group curves of the children of sweep run ``parent_id``, logged on it; the curves."""
    from hx.analysis.store import find_runs

    curves = group_curves(client, find_runs(client, experiment, parent=parent_id))
    log(client, parent_id, curves)
    return curves
