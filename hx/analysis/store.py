"""Finding runs in the MLflow store that ``hx-run`` writes to (hx.store.tracking), and reading their metrics.

Every function takes an ``MlflowClient``; :func:`connect` makes one for the same store ``hx-run`` would
use: an explicit URI, else ``$MLFLOW_TRACKING_URI``, else ``sqlite:///<cwd>/mlflow.db``.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from hx.store.tracking import resolve_uri

PARENT_TAG = "mlflow.parentRunId"
SWEEP_TAG = "hx.sweep"
SWEEP_NAME_TAG = "hx.sweep_name"
PAGE = 1000


class NoRuns(LookupError):
    """The store has no runs matching a query (the message says which)."""


NO_STORE_HINT = "pass --uri or set MLFLOW_TRACKING_URI"  # the command line's; hx.api says it in Python


def connect(uri: str | None = None, cwd: str | os.PathLike | None = None, hint: str = NO_STORE_HINT):
    """An ``MlflowClient`` on ``uri`` resolved as hx-run resolves it (see hx.store.tracking.resolve_uri).

    A SQLite store that does not exist is an error here (NoRuns, ending with ``hint``: how the caller
    names another store): a report must not create an empty store.
    """
    resolved = resolve_uri(uri, cwd or Path.cwd())
    if resolved.startswith("sqlite:///"):
        path = Path(resolved[len("sqlite:///"):])
        if not path.is_file():
            raise NoRuns(f"no MLflow store at {resolved} (no such file); {hint}")
    from mlflow.tracking import MlflowClient  # after the check: a missing store is refused without MLflow

    return MlflowClient(tracking_uri=resolved)


def _quote(value) -> str:
    return "'" + str(value).replace("'", "\\'") + "'"


def _search(client, experiment_ids: list[str], filter_string: str, order_by: list[str] | None = None,
            max_results: int | None = None) -> list:
    runs, token = [], None
    while True:
        page = client.search_runs(experiment_ids, filter_string=filter_string, max_results=PAGE,
                                  order_by=order_by, page_token=token)
        runs.extend(page)
        token = page.token
        if not token or (max_results is not None and len(runs) >= max_results):
            return runs[:max_results] if max_results is not None else runs


def _experiment_ids(client, experiment: str) -> list[str]:
    exp = client.get_experiment_by_name(experiment)
    return [] if exp is None else [exp.experiment_id]


def is_sweep_parent(run) -> bool:
    return run.data.tags.get(SWEEP_TAG) == "true"


def sweeps(client, name: str | None = None, experiment: str = "hx") -> list:
    """Sweep parent runs (tag ``hx.sweep=true``), newest first; only those named ``name`` if given."""
    ids = _experiment_ids(client, experiment)
    if not ids:
        return []
    where = f"tags.`{SWEEP_TAG}` = 'true'"
    if name is not None:
        where += f" and tags.`{SWEEP_NAME_TAG}` = {_quote(name)}"
    return _search(client, ids, where, order_by=["attributes.start_time DESC"])


def latest_sweep(client, name: str | None = None, experiment: str = "hx"):
    """The newest sweep parent run named ``name`` (``hx.sweep_name``: chain, table1, table2, sweep), or
    the newest of any name when ``name`` is None; None when there is none."""
    found = sweeps(client, name, experiment)
    return found[0] if found else None


def find_runs(client, experiment: str = "hx", parent: str | None = None, sweep: str | None = None,
              method: str | None = None, env: str | None = None, seed: int | str | None = None,
              kind: str | None = None, status: str | None = None) -> list:
    """Job runs (never sweep parents) matching every filter given, oldest first.

    Args:
        experiment: the MLflow experiment (``tracking.experiment``).
        parent: the id of a sweep's parent run: only its children.
        sweep: a sweep name (``hx.sweep_name``): the children of the newest sweep of that name; no runs
            when there is no such sweep. Ignored when ``parent`` is given.
        method, env, seed, kind: the run tags ``method``, ``env``, ``seed`` and ``experiment``
            (``explore`` or ``transfer``).
        status: an MLflow run status (``FINISHED``, ``FAILED``, ``RUNNING``, ...).
    """
    ids = _experiment_ids(client, experiment)
    if not ids:
        return []
    if parent is None and sweep is not None:
        found = latest_sweep(client, sweep, experiment)
        if found is None:
            return []
        parent = found.info.run_id
    clauses = []
    if parent is not None:
        clauses.append(f"tags.`{PARENT_TAG}` = {_quote(parent)}")
    for tag, value in (("method", method), ("env", env), ("seed", seed), ("experiment", kind)):
        if value is not None:
            clauses.append(f"tags.`{tag}` = {_quote(value)}")
    if status is not None:
        clauses.append(f"attributes.status = {_quote(status)}")
    runs = _search(client, ids, " and ".join(clauses), order_by=["attributes.start_time ASC"])
    return [r for r in runs if not is_sweep_parent(r)]


def metric_history(client, run_id: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """The logged values of ``key``: (steps (T,), values (T,)), sorted by step; where a step was logged
    more than once the latest value counts. Empty arrays when the run never logged ``key``."""
    history = client.get_metric_history(run_id, key)
    latest: dict[int, tuple[int, float]] = {}
    for m in history:
        if m.step not in latest or m.timestamp >= latest[m.step][0]:
            latest[m.step] = (m.timestamp, m.value)
    steps = np.array(sorted(latest), dtype=np.int64)
    values = np.array([latest[s][1] for s in steps.tolist()], dtype=np.float64)
    return steps, values


def describe(run) -> str:
    """``name (id)`` of a run, for messages."""
    return f"{run.info.run_name} ({run.info.run_id})"
