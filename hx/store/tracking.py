"""MLflow: one run per job, one parent run per sweep, params, tags, metrics and artifacts.

The store defaults to ``sqlite:///<absolute launch directory>/mlflow.db`` (MLflow 3 would otherwise
resolve ``mlflow.db`` against whatever the working directory is); ``tracking.uri`` or the
``MLFLOW_TRACKING_URI`` environment variable override it, in that order.
"""
from __future__ import annotations

import contextlib
import json
import os
import re
import time
from pathlib import Path
from typing import Any


def resolve_uri(uri: str | None, launch_dir: str | os.PathLike) -> str:
    """Absolute tracking URI: explicit value, else $MLFLOW_TRACKING_URI, else <launch_dir>/mlflow.db."""
    uri = uri or os.environ.get("MLFLOW_TRACKING_URI")
    if not uri:
        return f"sqlite:///{Path(launch_dir).resolve() / 'mlflow.db'}"
    if uri.startswith("sqlite:///") and not uri.startswith("sqlite:////"):
        return f"sqlite:///{Path(uri[len('sqlite:///'):]).resolve()}"
    if "://" not in uri:  # a bare path: a sqlite file
        return f"sqlite:///{Path(uri).resolve()}"
    return uri


def artifact_root(uri: str, configured: str | None) -> str | None:
    """Where a new experiment keeps artifacts: configured, or beside the sqlite file."""
    if configured:
        return Path(configured).resolve().as_uri()
    if uri.startswith("sqlite:///"):
        return (Path(uri[len("sqlite:///"):]).parent / "mlartifacts").as_uri()
    return None


@contextlib.contextmanager
def store_lock(uri: str):
    """Hold an exclusive lock beside a SQLite store (``<db>.lock``) while opening it.

    MLflow creates and migrates a SQLite store's tables when a client first opens it; two jobs doing
    so at once fail ("table experiments already exists", "duplicate column name") or leave it
    half-migrated. Other stores need no lock.
    """
    if not uri.startswith("sqlite:///"):
        yield
        return
    import fcntl

    path = Path(uri[len("sqlite:///"):])
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(f"{path}.lock", "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def experiment_id(client, name: str, root: str | None) -> str:
    """Id of the MLflow experiment `name`, created (with an absolute artifact root) if missing."""
    exp = client.get_experiment_by_name(name)
    if exp is not None:
        return exp.experiment_id
    try:
        return client.create_experiment(name, artifact_location=root)
    except Exception:  # created meanwhile by a parallel job
        exp = client.get_experiment_by_name(name)
        if exp is None:
            raise
        return exp.experiment_id


def flatten(node: Any, prefix: str = "") -> dict[str, str]:
    """Dot-separated keys -> string values (lists kept whole), for MLflow params."""
    out: dict[str, str] = {}
    if isinstance(node, dict):
        for key, value in node.items():
            out.update(flatten(value, f"{prefix}{key}."))
        return out
    out[prefix[:-1]] = json.dumps(node) if isinstance(node, (list, tuple)) else str(node)
    return out


UI_PORT = 5000


def ui_base(uri: str) -> str:
    """Where the MLflow UI over store ``uri`` is: a tracking server is its own UI; a file store is
    shown by ``ui_command(uri)`` on loopback."""
    if uri.startswith(("http://", "https://")):
        return uri.rstrip("/")
    return f"http://127.0.0.1:{UI_PORT}"


def ui_command(uri: str) -> str | None:
    """The command that opens the UI over store ``uri`` (None: a server, already serving its UI)."""
    if uri.startswith(("http://", "https://")):
        return None
    return f"mlflow ui --backend-store-uri {uri} --host 127.0.0.1 --port {UI_PORT}"


def ui_link(uri: str, exp_id: str, run_id: str | None = None) -> str:
    base = f"{ui_base(uri)}/#/experiments/{exp_id}/runs"
    return f"{base}/{run_id}" if run_id else base


def ui_hint(uri: str, exp_id: str, run_id: str | None = None) -> str:
    """'open it: <command>, then <link>' for the store actually used."""
    command = ui_command(uri)
    link = ui_link(uri, exp_id, run_id)
    return f"`{command}`, then {link}" if command else link


class Run:
    """One MLflow run for one job, driven through MlflowClient (no global active-run state).

    With ``resume_run_id`` the run is reopened (status RUNNING again) instead of created, and any
    metric whose step was logged already is not logged again: a resumed job replays no step twice.
    Calls that meet SQLite's "database is locked" (parallel jobs on one file) are retried.
    """

    def __init__(
        self,
        uri: str,
        experiment: str,
        run_name: str,
        tags: dict[str, str],
        parent_run_id: str | None = None,
        artifact_location: str | None = None,
        resume_run_id: str | None = None,
    ) -> None:
        from mlflow.tracking import MlflowClient
        from mlflow.utils.mlflow_tags import MLFLOW_PARENT_RUN_ID, MLFLOW_RUN_NAME

        self.uri = uri
        self.logged_steps: dict[str, int] = {}  # metric -> last step in the store (resumed runs)
        with store_lock(uri):  # parallel jobs must not create or migrate a new store's tables at once
            self.client = MlflowClient(tracking_uri=uri)
            self.experiment_id = retry_locked(experiment_id, self.client, experiment, artifact_location)
        self.name = run_name
        self.resumed_tags: dict[str, str] = {}  # a resumed run's tags as the store had them
        if resume_run_id:
            self.run_id = resume_run_id
            retry_locked(self.client.update_run, resume_run_id, status="RUNNING")
            resumed = retry_locked(self.client.get_run, resume_run_id)
            self.resumed_tags = dict(resumed.data.tags)
            for key in resumed.data.metrics:
                history = retry_locked(self.client.get_metric_history, resume_run_id, key)
                self.logged_steps[key] = max(m.step for m in history)
            return
        all_tags = dict(tags)
        all_tags[MLFLOW_RUN_NAME] = run_name
        if parent_run_id:
            all_tags[MLFLOW_PARENT_RUN_ID] = parent_run_id
        run = retry_locked(self.client.create_run, self.experiment_id, tags=all_tags, run_name=run_name)
        self.run_id = run.info.run_id

    def log_params(self, params: dict[str, str]) -> None:
        from mlflow.entities import Param

        items = [Param(k, v[:6000]) for k, v in sorted(params.items())]
        for i in range(0, len(items), 100):
            retry_locked(self.client.log_batch, self.run_id, params=items[i : i + 100])

    def log_metrics(self, metrics: dict[str, float], step: int) -> None:
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        fresh = [Metric(k, float(v), now, step) for k, v in metrics.items() if step > self.logged_steps.get(k, -1)]
        if fresh:
            retry_locked(self.client.log_batch, self.run_id, metrics=fresh)

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        retry_locked(self.client.log_artifact, self.run_id, str(path), artifact_path)

    def set_tag(self, key: str, value: str) -> None:
        retry_locked(self.client.set_tag, self.run_id, key, value)

    def end(self, status: str = "FINISHED") -> None:
        retry_locked(self.client.set_terminated, self.run_id, status=status)

    def link(self) -> str:
        return ui_link(self.uri, self.experiment_id, self.run_id)


def run_status(uri: str, run_id: str) -> str | None:
    """The status of run ``run_id`` in the store at ``uri`` (RUNNING, FINISHED, ...), None if absent."""
    from mlflow.tracking import MlflowClient

    with store_lock(uri):
        client = MlflowClient(tracking_uri=uri)
    try:
        return retry_locked(client.get_run, run_id).info.status
    except Exception as err:
        if "database is locked" in str(err):
            raise
        return None


RETRY_TIMEOUT_S = 300.0  # tracking.retry_timeout_s; hx.run.sweep_parent.SweepParentRun.on_job_start sets it in each job
# The store did not process the request (any call may be resent), or it may have (resent unless
# create_run, which would make a second run; hx's other calls are idempotent: a metric carries its
# timestamp, and MLflow drops an identical copy).
_UNSENT = re.compile(r"database is locked|TEMPORARILY_UNAVAILABLE|Failed to establish a new connection|refused")
_MAYBE_SENT = re.compile(r"Connection aborted|RemoteDisconnected|Connection reset|Read timed out|"
                         r"(error code|too many) 50[234]")
_gave_up: set[str] = set()  # stores that stayed away past the timeout: later calls try once


class TrackingUnavailable(RuntimeError):
    """The store stayed unreachable (or locked) for longer than tracking.retry_timeout_s."""


def set_retry_timeout(seconds: Any) -> None:
    """Set ``RETRY_TIMEOUT_S`` to ``tracking.retry_timeout_s`` (a number of seconds >= 0)."""
    global RETRY_TIMEOUT_S
    try:
        value = float(seconds)
    except (TypeError, ValueError):
        value = -1.0
    if not value >= 0:  # NaN too
        raise ValueError(f"tracking.retry_timeout_s={seconds!r}: expected a number of seconds >= 0")
    RETRY_TIMEOUT_S = value


def retry_locked(call, *args, **kwargs):
    """``call(*args, **kwargs)``, retried with growing pauses for up to ``RETRY_TIMEOUT_S`` s (or
    $HX_TRACKING_RETRY_TIMEOUT_S) while a SQLite store answers "database is locked" or an HTTP store
    is unreachable (refused or dropped connection, 502-504, its database TEMPORARILY_UNAVAILABLE);
    then TrackingUnavailable, and later calls to that store try once until one succeeds. MLflow's
    own HTTP retries run inside each attempt, kept short (MLFLOW_HTTP_REQUEST_MAX_RETRIES=3,
    MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR=1 unless set). Any other error is raised at once."""
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "3")
    os.environ.setdefault("MLFLOW_HTTP_REQUEST_BACKOFF_FACTOR", "1")
    timeout = float(os.environ.get("HX_TRACKING_RETRY_TIMEOUT_S", RETRY_TIMEOUT_S))
    name = getattr(call, "__name__", "call")
    store = str(getattr(getattr(call, "__self__", None), "tracking_uri", "the store"))
    start, attempt = time.monotonic(), 0
    while True:
        try:
            result = call(*args, **kwargs)
            _gave_up.discard(store)
            return result
        except Exception as err:  # MlflowException, RestException or SQLAlchemy's OperationalError
            text, waited = str(err), time.monotonic() - start
            if not (_UNSENT.search(text) or (name != "create_run" and _MAYBE_SENT.search(text))):
                raise
            if store in _gave_up or waited >= timeout:
                _gave_up.add(store)
                raise TrackingUnavailable(
                    f"{store} did not take {name} for {waited:.0f} s (tracking.retry_timeout_s={timeout:g}): "
                    f"{text[:500]}. The job's checkpoint is kept: rerun the same command to resume.") from err
            time.sleep(min(0.05 * 1.3 ** attempt, 5.0, max(timeout - waited, 0.0)))
            attempt += 1
