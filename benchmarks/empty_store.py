"""``--quick``'s MLflow store: one migrated empty SQLite store, made once per benchmark process and
copied into the folder of each ``hx-run`` command that would otherwise create its own.

MLflow makes a new SQLite store by creating its tables and then running every schema migration, a few
seconds of CPU per store. A quick run (``tests/test_bench.py``) times commands only to see that they
run, so it pays that once; the full suite leaves each command to create its store as a user's first
run does (``chain_run``, ``chain_explore``) or lets an untimed warm-up round create it (``startup``).
"""
from __future__ import annotations

import atexit
import shutil
import sqlite3
import tempfile
from pathlib import Path

_made: Path | None = None


def _template() -> Path:
    """This process's migrated empty store, made on first use and removed at exit."""
    global _made
    if _made is None:
        from mlflow.store.tracking.sqlalchemy_store import SqlAlchemyStore

        folder = Path(tempfile.mkdtemp(prefix="hx-bench-store-"))
        atexit.register(shutil.rmtree, folder, ignore_errors=True)
        store = SqlAlchemyStore(f"sqlite:///{folder / 'mlflow.db'}", str(folder / "mlruns"))
        store.engine.dispose()
        _made = folder / "mlflow.db"
    return _made


def copy_empty_store(db: Path) -> Path:
    """An empty store at ``db`` (which must not exist yet), as an ``hx-run`` started in ``db``'s folder
    would have created it: the Default experiment's artifacts go to ``<folder>/mlruns/0``. Returns ``db``."""
    if db.exists():
        raise FileExistsError(f"copy_empty_store: {db} exists; expected a path with no store yet")
    shutil.copyfile(_template(), db)
    con = sqlite3.connect(db)
    try:
        with con:
            con.execute("UPDATE experiments SET artifact_location = ? WHERE experiment_id = 0",
                        (str(db.parent.resolve() / "mlruns" / "0"),))
    finally:
        con.close()
    return db
