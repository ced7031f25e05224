"""hx-server (MLflow on a real PostgreSQL, started here in a temporary directory on 127.0.0.1): a run
logged through it loses and doubles nothing when the server is stopped and started again mid-run or
when PostgreSQL is restarted under it; hx-migrate copies a nested SQLite sweep into it; a store that
stays away fails the call with a clear message. Skipped, with the reason, where no PostgreSQL can be
started (no binaries, no psycopg)."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

import pytest
from store_template import seed_store

from hx.run import sweep_parent
from hx.store import tracking
from hx.store.postgres import Postgres, free_port, postgres_bin

STEPS = 10
KEYS = ("reward", "loss")


class HxServer:
    """The ``hx-server`` console script as a user starts it, on one data directory and port."""

    def __init__(self, data_dir: Path) -> None:
        self.data_dir, self.port = data_dir, free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.proc: subprocess.Popen | None = None
        self.pg_port = 0

    def start(self) -> None:
        cmd = [sys.executable, "-m", "hx.store.server", "--data-dir", str(self.data_dir), "--port", str(self.port),
               "--workers", "1"]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1"})
        lines = []
        for line in self.proc.stdout:  # ends when the process exits
            lines.append(line)
            if "PostgreSQL" in line:
                self.pg_port = int(line.rsplit(":", 1)[1])
            if "tracking.uri=" in line:
                assert line.split("tracking.uri=")[1].strip() == self.url
                threading.Thread(target=self.proc.stdout.read, daemon=True).start()  # keep the pipe drained
                return
        code = self.proc.wait()
        raise AssertionError(f"hx-server exited with {code} before printing tracking.uri:\n{''.join(lines)}")

    def stop(self) -> int:
        self.proc.send_signal(signal.SIGTERM)
        return self.proc.wait(timeout=60)


@pytest.fixture(scope="module")
def server():
    try:
        postgres_bin()
        import psycopg  # noqa: F401  (MLflow's driver for postgresql:// stores)
    except (RuntimeError, ImportError) as err:
        pytest.skip(f"no PostgreSQL can be started here: {err}")
    data_dir = Path(tempfile.mkdtemp(prefix="hx-server-test-", dir="/tmp"))
    data_dir.chmod(0o711)  # PostgreSQL runs as an unprivileged user when we are root
    srv = None
    try:
        pg = Postgres(data_dir)
        try:  # initdb and a first start: the only step allowed to skip
            pg.start()
        except (RuntimeError, OSError) as err:
            pytest.skip(f"no PostgreSQL can be started here: {err}")
        pg.stop()
        srv = HxServer(data_dir)
        srv.start()
        yield srv
        assert srv.stop() == 0, "hx-server did not exit cleanly on SIGTERM"
        assert not Postgres(data_dir, srv.pg_port).running(), "PostgreSQL still runs after hx-server stopped"
    finally:
        if srv is not None and srv.proc is not None and srv.proc.poll() is None:
            srv.proc.kill()
        if (data_dir / "postgres" / "postmaster.pid").exists():
            Postgres(data_dir).stop()
        shutil.rmtree(data_dir, ignore_errors=True)


@pytest.fixture(autouse=True)
def _bounded_retries(monkeypatch):
    monkeypatch.setenv("HX_TRACKING_RETRY_TIMEOUT_S", "180")  # a broken restart fails the test, not hangs it


def _later(delay: float, fn) -> Future:
    """``fn()`` after ``delay`` s in a thread; ``.result()`` waits for it and re-raises what it raised."""
    return ThreadPoolExecutor(1).submit(lambda: (time.sleep(delay), fn()))


def _answers(url: str) -> bool:
    """Whether an MLflow server answers its health check at ``url`` now."""
    try:
        with urllib.request.urlopen(f"{url}/health", timeout=5) as response:
            return response.status == 200
    except OSError:
        return False


def _log_steps(run: tracking.Run, steps: range) -> None:
    for step in steps:
        run.log_metrics({k: step * (i + 1) / 10 for i, k in enumerate(KEYS)}, step)


def _check_run(url: str, run_id: str, artifacts: set[str]) -> None:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(url)
    run = client.get_run(run_id)
    assert run.info.status == "FINISHED"
    assert run.data.params == {"a": "1", "b": "two"}
    for i, key in enumerate(KEYS):
        history = client.get_metric_history(run_id, key)
        assert sorted(m.step for m in history) == list(range(STEPS)), (key, [m.step for m in history])
        assert all(m.value == m.step * (i + 1) / 10 for m in history)
    assert {a.path for a in client.list_artifacts(run_id)} == artifacts


def _new_run(url: str, name: str, tmp_path: Path) -> tracking.Run:
    run = tracking.Run(url, "hx-test", run_name=name, tags={"seed": "0"})
    run.log_params({"a": "1", "b": "two"})
    (tmp_path / "first.txt").write_text("logged before")
    run.log_artifact(tmp_path / "first.txt")
    _log_steps(run, range(STEPS // 2))
    return run


def _descendants(pid: int) -> list[str]:
    """The command lines of every process below ``pid`` (from /proc)."""
    parents: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            parents.setdefault(int(stat.read_text().rsplit(")", 1)[1].split()[1]), []).append(int(stat.parent.name))
        except (OSError, ValueError, IndexError):
            continue
    found, todo = [], list(parents.get(pid, []))
    while todo:
        child = todo.pop()
        todo += parents.get(child, [])
        try:
            found.append(Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ").decode())
        except OSError:
            continue
    return found


def test_hx_server_starts_its_mlflow_server_without_the_job_workers(server):
    below = _descendants(server.proc.pid)  # (PostgreSQL daemonizes: it is not below)
    assert any("mlflow" in c and " server " in f"{c} " for c in below), below
    assert not [c for c in below if "huey" in c], "MLflow's job workers were started: " + "; ".join(below)


def test_a_run_survives_hx_server_stopped_and_started_again_mid_run(server, tmp_path):
    run = _new_run(server.url, "restart", tmp_path)
    assert server.stop() == 0
    restarter = _later(2, server.start)
    assert not _answers(server.url), "the server was never away"  # when the logging below starts
    try:
        _log_steps(run, range(STEPS // 2, STEPS))  # the first of these meet no server and are retried
        (tmp_path / "second.txt").write_text("logged after")
        run.log_artifact(tmp_path / "second.txt")
        run.end()
    finally:
        restarter.result()
    _check_run(server.url, run.run_id, {"first.txt", "second.txt"})
    files = {p.name for p in (server.data_dir / "artifacts").rglob("*.txt")}
    assert {"first.txt", "second.txt"} <= files, "artifacts are not in the server's artifact store"


def test_a_run_survives_postgresql_restarted_under_the_server(server, tmp_path):
    run = _new_run(server.url, "postgres-restart", tmp_path)
    pg = Postgres(server.data_dir, server.pg_port)
    pg.stop()
    restarter = _later(2, pg.start)
    try:
        _log_steps(run, range(STEPS // 2, STEPS))  # the server answers TEMPORARILY_UNAVAILABLE meanwhile
        run.end()
    finally:
        restarter.result()
    _check_run(server.url, run.run_id, {"first.txt"})


def _sqlite_sweep(tmp_path: Path) -> str:
    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"  # a copied empty store: its making is not the question
    root = tracking.artifact_root(uri, None)
    parent = tracking.Run(uri, "hx", run_name="sweep", tags={"hx.sweep": "true"}, artifact_location=root)
    for seed in (0, 1):
        child = tracking.Run(uri, "hx", run_name=f"job-{seed}", tags={"seed": str(seed)},
                             parent_run_id=parent.run_id, artifact_location=root)
        child.log_params({"seed": str(seed), "lr": "0.001"})
        for step in range(1, 8):
            child.log_metrics({"explored": step * (seed + 1), "loss": 1 / step}, step)
        (tmp_path / "nested" / "deep").mkdir(parents=True, exist_ok=True)
        (tmp_path / "nested" / "deep" / "curve.json").write_text(json.dumps([seed]))
        child.client.log_artifacts(child.run_id, str(tmp_path / "nested"), "plots")
        (tmp_path / "config.yaml").write_text(f"seed: {seed}\n")
        child.log_artifact(tmp_path / "config.yaml")
        child.end("FAILED" if seed else "FINISHED")
    parent.end()
    return uri


def _rest(url: str, endpoint: str, **query) -> dict:
    from urllib.parse import urlencode

    with urllib.request.urlopen(f"{url}/api/2.0/mlflow/{endpoint}?{urlencode(query)}", timeout=30) as resp:
        return json.loads(resp.read())


def test_migration_of_a_nested_sqlite_sweep_keeps_runs_and_metric_histories(server, tmp_path):
    from mlflow.tracking import MlflowClient

    from hx.store.migrate import MIGRATED, PARENT, main, migrate

    source = _sqlite_sweep(tmp_path)
    assert main(["--from", source, "--to", server.url]) == 0
    assert migrate(source, server.url)["skipped"] == 3  # a second pass copies nothing twice
    src, dst = MlflowClient(source), MlflowClient(server.url)
    src_runs = src.search_runs([src.get_experiment_by_name("hx").experiment_id])
    exp_id = _rest(server.url, "experiments/get-by-name", experiment_name="hx")["experiment"]["experiment_id"]
    copies = {}
    for run in dst.search_runs([exp_id]):
        origin = run.data.tags.get(MIGRATED, "")
        if origin.startswith(f"{source}#"):
            assert origin.rsplit("#", 1)[1] not in copies, f"{origin} copied twice"
            copies[origin.rsplit("#", 1)[1]] = run.info.run_id
    assert set(copies) == {r.info.run_id for r in src_runs}
    for run in src_runs:
        new = _rest(server.url, "runs/get", run_id=copies[run.info.run_id])["run"]
        assert new["info"]["status"] == run.info.status and new["info"]["run_name"] == run.info.run_name
        assert {p["key"]: p["value"] for p in new["data"].get("params", [])} == run.data.params
        tags = {t["key"]: t["value"] for t in new["data"]["tags"]}
        if PARENT in run.data.tags:
            assert tags.pop(PARENT) == copies[run.data.tags[PARENT]]
        assert {k: v for k, v in tags.items() if k != MIGRATED} == {
            k: v for k, v in run.data.tags.items() if k != PARENT}
        for key in run.data.metrics:
            got = _rest(server.url, "metrics/get-history", run_id=copies[run.info.run_id], metric_key=key)["metrics"]
            want = src.get_metric_history(run.info.run_id, key)
            assert sorted((m["step"], m["value"], int(m["timestamp"])) for m in got) == sorted(
                (m.step, m.value, m.timestamp) for m in want)
        listed = {a.path for a in src.list_artifacts(run.info.run_id)}
        assert {a.path for a in dst.list_artifacts(copies[run.info.run_id])} == listed
        if "plots" in listed:
            local = dst.download_artifacts(copies[run.info.run_id], "plots/deep/curve.json", str(tmp_path / "dl"))
            assert json.loads(Path(local).read_text()) == [int(run.data.params["seed"])]


def test_a_store_that_stays_away_fails_the_call_with_a_clear_message(monkeypatch):
    from mlflow.tracking import MlflowClient

    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    monkeypatch.setenv("HX_TRACKING_RETRY_TIMEOUT_S", "1.5")
    monkeypatch.setattr(tracking, "_gave_up", set())
    slept = []  # tracking's clock moves only when it sleeps: the waiting is counted, not timed
    clock = type("Clock", (), {"monotonic": staticmethod(lambda: sum(slept)), "sleep": staticmethod(slept.append),
                               "time": staticmethod(time.time)})
    monkeypatch.setattr(tracking, "time", clock)
    client = MlflowClient(f"http://127.0.0.1:{free_port()}")  # nothing listens there
    with pytest.raises(tracking.TrackingUnavailable, match=r"tracking.retry_timeout_s=1.5.*rerun the same command"):
        tracking.retry_locked(client.get_experiment_by_name, "hx")
    assert len(slept) > 5 and sum(slept) == pytest.approx(1.5)  # retried with pauses for the whole 1.5 s
    assert slept == sorted(slept[:-1]) + slept[-1:]  # growing pauses, the last one cut to the time left
    del slept[:]
    with pytest.raises(tracking.TrackingUnavailable):  # given up already: one try, no second wait
        tracking.retry_locked(client.get_experiment_by_name, "hx")
    assert slept == []
    with pytest.raises(ValueError, match=r"tracking.retry_timeout_s='soon': expected a number"):
        tracking.set_retry_timeout("soon")


def test_create_run_is_not_resent_once_it_may_have_reached_the_server(monkeypatch):
    monkeypatch.setattr(tracking.time, "sleep", lambda s: None)
    calls = []

    def create_run():
        calls.append(1)
        raise RuntimeError("failed with exception ('Connection aborted.', RemoteDisconnected('closed'))")

    with pytest.raises(RuntimeError, match="Connection aborted"):
        tracking.retry_locked(create_run)
    assert calls == [1]


def test_a_data_dir_postgresql_cannot_enter_is_refused_naming_the_directory():
    try:
        postgres_bin()
    except RuntimeError as err:
        pytest.skip(f"no PostgreSQL here: {err}")
    if os.geteuid() != 0:
        pytest.skip("only root hands PostgreSQL to another OS user")
    base = Path(tempfile.mkdtemp(prefix="hx-server-test-", dir="/tmp"))
    try:
        base.chmod(0o711)
        closed = base / "closed"
        closed.mkdir(mode=0o700)
        with pytest.raises(RuntimeError, match=rf"cannot enter {closed} .*chmod o\+x {closed}"):
            Postgres(closed / "data").initdb()
    finally:
        shutil.rmtree(base)


def test_hx_migrate_names_what_is_wrong_with_its_arguments(tmp_path, capsys):
    from hx.store.migrate import main

    assert main(["--from", str(tmp_path / "none.db"), "--to", "http://127.0.0.1:1"]) == 1
    assert "no such SQLite file" in capsys.readouterr().err
    assert main(["--from", str(tmp_path / "none.db"), "--to", "sqlite:///x.db"]) == 1
    assert "expected a tracking server's http://host:port" in capsys.readouterr().err


def test_each_job_takes_its_retry_timeout_from_the_config(monkeypatch):
    from omegaconf import OmegaConf

    monkeypatch.setattr(tracking, "RETRY_TIMEOUT_S", tracking.RETRY_TIMEOUT_S)
    cfg = OmegaConf.create({"tracking": {"retry_timeout_s": 12}})
    sweep_parent.SweepParentRun().on_job_start(cfg, task_function=None)
    assert tracking.RETRY_TIMEOUT_S == 12.0
    with pytest.raises(ValueError, match=r"tracking.retry_timeout_s=-1: expected a number of seconds >= 0"):
        sweep_parent.SweepParentRun().on_job_start(OmegaConf.create({"tracking": {"retry_timeout_s": -1}}))
