"""Tracking URIs always resolve to absolute locations; params flatten to dotted keys."""
from __future__ import annotations

from pathlib import Path

from hx.store.tracking import artifact_root, flatten, resolve_uri


def test_default_store_is_an_absolute_sqlite_file_in_the_launch_dir(tmp_path, monkeypatch):
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert resolve_uri(None, tmp_path) == f"sqlite:///{tmp_path.resolve()}/mlflow.db"


def test_environment_variable_overrides_the_default_and_config_overrides_both(tmp_path, monkeypatch):
    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://127.0.0.1:5001")
    assert resolve_uri(None, tmp_path) == "http://127.0.0.1:5001"
    assert resolve_uri("http://127.0.0.1:5002", tmp_path) == "http://127.0.0.1:5002"


def test_relative_sqlite_and_bare_paths_become_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    assert resolve_uri("sqlite:///runs/x.db", "/elsewhere") == f"sqlite:///{tmp_path.resolve()}/runs/x.db"
    assert resolve_uri("store.db", "/elsewhere") == f"sqlite:///{tmp_path.resolve()}/store.db"


def test_artifacts_sit_beside_the_sqlite_file(tmp_path):
    root = artifact_root(f"sqlite:///{tmp_path}/mlflow.db", None)
    assert root == (tmp_path / "mlartifacts").as_uri()
    assert artifact_root("http://127.0.0.1:5000", None) is None
    assert Path(artifact_root("http://x", str(tmp_path / "a"))[len("file://"):]) == tmp_path / "a"


def test_flatten_config_to_params():
    flat = flatten({"model": {"fit": {"steps": 10}, "hidden_sizes": [2, 3]}, "seed": 0})
    assert flat == {"model.fit.steps": "10", "model.hidden_sizes": "[2, 3]", "seed": "0"}


def _open_one_run(uri: str, name: str) -> None:
    """A job's first call on the store: open run ``name`` and end it (in a process of its own)."""
    from hx.store.tracking import Run

    Run(uri, "hx", run_name=name, tags={}).end()


def test_parallel_jobs_opening_a_new_sqlite_store_all_get_their_run(tmp_path):
    """Jobs that create the store's tables at the same moment race; every one must still open its run.
    Each job is a process of its own, forked off this one once MLflow is imported (importing it is about
    4 s of CPU a process and not the question), so the three reach the new store together."""
    import multiprocessing

    import mlflow.store.tracking.sqlalchemy_store  # noqa: F401  (what a job imports to open a SQLite store)
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    assert not (tmp_path / "mlflow.db").exists()
    fork = multiprocessing.get_context("fork")
    jobs = [fork.Process(target=_open_one_run, args=(uri, f"job{i}")) for i in range(3)]
    for job in jobs:
        job.start()
    for job in jobs:
        job.join(timeout=120)
    assert [job.exitcode for job in jobs] == [0, 0, 0]  # a failed job prints its traceback to stderr
    client = MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
    assert sorted(r.info.run_name for r in runs) == ["job0", "job1", "job2"]
