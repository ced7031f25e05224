"""Four parallel jobs (hydra/launcher=local, n_jobs=4) lose no run and no metric step, on one
SQLite store and through an MLflow server on 127.0.0.1."""
from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from forked_cli import run_cli
from mlflow.tracking import MlflowClient
from store_template import seed_store

SEEDS = (0, 1, 2, 3)
EPISODES = 6
# Each job fits 2 minibatch steps per env step (10 at scale=smoke): its episodes, and so its writes, are
# as many as before. Most of a job's CPU is its joblib worker's imports, and the workers, started side
# by side, reach their jobs seconds apart: each job still runs while the next ones open theirs and log
# (measured on the loaded 2-core machine: the jobs began 5, 10 and 18 s after the first and ran 9-16 s
# each, every one beside another).
SWEEP = ["-m", "hydra/launcher=local", "hydra.launcher.n_jobs=4", f"seed={','.join(map(str, SEEDS))}",
         "scale=smoke", f"experiment.episodes={EPISODES}", "experiment.stop_when_complete=false", "model.fit.steps=2"]


def _sweep(tmp: Path, uri: str, *overrides: str) -> None:
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "OMP_NUM_THREADS": "1", "PYTHONUNBUFFERED": "1"}
    proc = run_cli([*SWEEP, *overrides, f"hydra.sweep.dir={tmp / 'sweep'}", f"tracking.uri={uri}"], tmp, env,
                   timeout=900)
    assert proc.returncode == 0, f"{proc.stdout}\n{proc.stderr}"


def _check_store(uri: str) -> None:
    client = MlflowClient(uri)
    runs = client.search_runs(client.get_experiment_by_name("hx").experiment_id)
    parents = [r for r in runs if r.data.tags.get("hx.sweep") == "true"]
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId")]
    assert len(parents) == 1 and len(children) == len(SEEDS)
    assert sorted(r.data.tags["seed"] for r in children) == [str(s) for s in SEEDS]
    for run in runs:
        assert run.info.status == "FINISHED", run.info.run_name
    for run in children:
        for key in ("transitions_explored", "states_visited", "model_loss"):
            steps = [m.step for m in client.get_metric_history(run.info.run_id, key)]
            assert sorted(steps) == list(range(1, EPISODES + 1)), (run.info.run_name, key, steps)
        assert "final_transitions_explored" in run.data.metrics
        assert {"config.yaml", "coverage.png"} <= {a.path for a in client.list_artifacts(run.info.run_id)}


def test_four_parallel_jobs_on_one_sqlite_store(tmp_path):
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    _sweep(tmp_path, uri)
    _check_store(uri)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def mlflow_server(tmp_path):
    """A loopback ``mlflow server`` on a copied empty SQLite store (its making is not the question: the
    jobs open a store the server has made, through the server)."""
    port = _free_port()
    seed_store(tmp_path / "server.db")
    mlflow = Path(sys.executable).parent / "mlflow"
    server = subprocess.Popen(
        [str(mlflow), "server", "--host", "127.0.0.1", "--port", str(port), "--workers", "1",
         "--backend-store-uri", f"sqlite:///{tmp_path / 'server.db'}",
         "--artifacts-destination", (tmp_path / "server-artifacts").as_uri()],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"})  # no huey workers: hx uses no server jobs
    url = f"http://127.0.0.1:{port}"
    deadline = time.time() + 180
    while True:
        try:
            with urllib.request.urlopen(f"{url}/health", timeout=2):
                break
        except OSError:
            if server.poll() is not None:
                raise AssertionError(f"mlflow server exited:\n{server.stderr.read()}") from None
            assert time.time() < deadline, "mlflow server did not answer within 180 s"
            time.sleep(0.5)
    yield url
    server.terminate()
    try:
        server.wait(timeout=30)
    except subprocess.TimeoutExpired:
        server.kill()


def test_four_parallel_jobs_through_a_loopback_mlflow_server(tmp_path, mlflow_server):
    # No file lock orders the jobs' opening of a server's store (the SQLite test's jobs open theirs one
    # after another), so the four start together: with 2 minibatch steps per env step their episodes'
    # writes still overlap.
    _sweep(tmp_path, mlflow_server)
    _check_store(mlflow_server)


def test_calls_that_meet_a_locked_database_are_retried_and_other_errors_are_not(monkeypatch):
    from hx.store import tracking

    monkeypatch.setattr(tracking.time, "sleep", lambda s: None)
    calls = []

    def flaky(x):
        calls.append(x)
        if len(calls) < 3:
            raise RuntimeError("(sqlite3.OperationalError) database is locked")
        return x * 2

    assert tracking.retry_locked(flaky, 21) == 42 and len(calls) == 3

    def broken():
        calls.append("broken")
        raise ValueError("no such table: runs")

    calls.clear()
    with pytest.raises(ValueError, match="no such table"):
        tracking.retry_locked(broken)
    assert calls == ["broken"]
