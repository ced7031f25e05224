"""The suite's copied empty store is the store MLflow itself creates (tests/store_template.py)."""
from __future__ import annotations

import os
import sqlite3

from mlflow.tracking import MlflowClient
from store_template import seed_store


def _schema(db) -> dict:
    with sqlite3.connect(db) as con:
        # each table's definition as a set of lines: MLflow's own migrations write a table's CHECK
        # constraints in an order that differs from one store to the next
        tables = {(kind, name): sorted((sql or "").replace(",", ",\n").splitlines())
                  for kind, name, sql in con.execute("SELECT type, name, sql FROM sqlite_master")
                  if not name.startswith("sqlite_")}
        version = con.execute("SELECT version_num FROM alembic_version").fetchall()
        experiments = con.execute(
            "SELECT experiment_id, name, artifact_location, lifecycle_stage FROM experiments").fetchall()
    con.close()
    return {"tables": tables, "version": version, "experiments": experiments}


def test_a_seeded_store_is_what_mlflow_creates_in_that_directory(tmp_path, monkeypatch):
    (tmp_path / "made").mkdir()
    monkeypatch.chdir(tmp_path / "made")  # MLflow puts the Default experiment's artifacts under the cwd
    MlflowClient(f"sqlite:///{tmp_path / 'made' / 'mlflow.db'}").search_experiments()
    seeded = seed_store(tmp_path / "seeded" / "mlflow.db")
    made, copy = _schema(tmp_path / "made" / "mlflow.db"), _schema(seeded)
    assert copy["tables"] == made["tables"] and copy["version"] == made["version"]
    assert [e[0:2] + e[3:] for e in copy["experiments"]] == [e[0:2] + e[3:] for e in made["experiments"]]
    assert made["experiments"][0][2] == str(tmp_path / "made" / "mlruns" / "0")
    assert copy["experiments"][0][2] == str(tmp_path / "seeded" / "mlruns" / "0")
    run = MlflowClient(f"sqlite:///{seeded}").create_run("0")  # the copy is a working store
    assert run.info.experiment_id == "0"


def test_a_store_that_exists_is_left_as_it_is(tmp_path):
    db = tmp_path / "mlflow.db"
    db.write_bytes(b"not a store")
    before = os.stat(db).st_mtime_ns
    assert seed_store(db) == db and db.read_bytes() == b"not a store" and os.stat(db).st_mtime_ns == before
