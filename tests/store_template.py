"""An empty MLflow SQLite store, created once per test process and copied where a test's first hx-run
would create its own.

MLflow builds a new SQLite store by creating its tables and then running every schema migration,
about 4 s of CPU on this suite's machines; most slow tests start from a new store, so the suite paid
that a hundred times over. A copy of one migrated empty store is the same file (the Default
experiment's artifact location is set to where MLflow would have put it), made in milliseconds.
Tests that check what happens when no store exists yet, or when parallel jobs create one, do not
seed theirs.
"""
from __future__ import annotations

import shutil
import sqlite3
import tempfile
from pathlib import Path

_template: Path | None = None


def _empty_store() -> Path:
    """This process's migrated empty store, made on first use."""
    global _template
    if _template is None:
        from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

        folder = Path(tempfile.mkdtemp(prefix="hx-empty-store-"))
        store = SqlAlchemyStore(f"sqlite:///{folder / 'mlflow.db'}", str(folder / "mlruns"))
        store.engine.dispose()
        _template = folder / "mlflow.db"
    return _template


def seed_store(db: Path, cwd: Path | None = None) -> Path:
    """Put an empty MLflow store at ``db`` unless a file is there, as the first hx-run launched in
    ``cwd`` (default: ``db``'s folder) would create it; returns ``db``."""
    if not db.exists():
        db.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(_empty_store(), db)
        with sqlite3.connect(db) as con:  # MLflow puts the Default experiment's artifacts in <cwd>/mlruns
            con.execute("UPDATE experiments SET artifact_location = ? WHERE experiment_id = 0",
                        (str((cwd or db.parent).resolve() / "mlruns" / "0"),))
        con.close()
    return db
