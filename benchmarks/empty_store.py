"""One migrated empty MLflow SQLite store per process, copied where an ``hx-run`` would create its own.

MLflow makes a new SQLite store by creating its tables and then running every schema migration, a few
seconds of CPU per store. A copy of one migrated empty store is the same file (the Default
experiment's artifact location set to where MLflow would have put it), made in milliseconds.
``benchmarks --quick`` (``chain_run``, ``chain_explore``, ``startup``) and the test suite
(``tests/store_template.py``, checked against a store MLflow makes by ``tests/test_store_template.py``)
start from such copies; the full benchmark suite leaves each command to create its store as a user's
first run does, or lets an untimed warm-up round create it.
"""
from __future__ import annotations

import atexit
import os
import shutil
import sqlite3
import tempfile
from pathlib import Path

_made: Path | None = None


def _remove(folder: Path, owner: int) -> None:
    if os.getpid() == owner:  # not in a forked child, whose exit would take the template from its parent
        shutil.rmtree(folder, ignore_errors=True)


def _template() -> Path:
    """This process's migrated empty store, made on first use and removed at the process's exit."""
    global _made
    if _made is None:
        from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

        folder = Path(tempfile.mkdtemp(prefix="hx-empty-store-"))
        atexit.register(_remove, folder, os.getpid())
        store = SqlAlchemyStore(f"sqlite:///{folder / 'mlflow.db'}", str(folder / "mlruns"))
        store.engine.dispose()
        _made = folder / "mlflow.db"
    return _made


def copy_empty_store(db: Path, cwd: Path | None = None) -> Path:
    """An empty store at ``db`` (which must not exist yet), as the first ``hx-run`` started in ``cwd``
    (default: ``db``'s folder) would have created it: the Default experiment's artifacts go to
    ``<cwd>/mlruns/0``. Returns ``db``."""
    if db.exists():
        raise FileExistsError(f"copy_empty_store: {db} exists; expected a path with no store yet")
    db.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(_template(), db)
    con = sqlite3.connect(db)
    try:
        with con:
            con.execute("UPDATE experiments SET artifact_location = ? WHERE experiment_id = 0",
                        (str((cwd or db.parent).resolve() / "mlruns" / "0"),))
    finally:
        con.close()
    return db
