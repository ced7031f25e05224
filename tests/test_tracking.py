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


def test_parallel_jobs_opening_a_new_sqlite_store_all_get_their_run(tmp_path):
    """Jobs that create the store's tables at the same moment race; every one must still open its run."""
    import subprocess
    import sys

    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    code = ("import sys; from hx.store.tracking import Run; "
            "Run(sys.argv[1], 'hx', run_name=sys.argv[2], tags={}).end()")
    procs = [subprocess.Popen([sys.executable, "-c", code, uri, f"job{i}"], stderr=subprocess.PIPE, text=True)
             for i in range(3)]
    errors = [p.communicate(timeout=120)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], errors
    from mlflow.tracking import MlflowClient

    client = MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
    assert sorted(r.info.run_name for r in runs) == ["job0", "job1", "job2"]
