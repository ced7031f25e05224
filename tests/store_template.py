"""An empty MLflow SQLite store where a test's first hx-run would create its own.

Most slow tests start from a new store, and MLflow builds one by running every schema migration,
about 4 s of CPU on this suite's machines: the suite paid that a hundred times over. Each test
process makes one migrated empty store and copies it (``benchmarks.empty_store``, which the quick
benchmarks use too). Tests that check what happens when no store exists yet, or when parallel jobs
create one, do not seed theirs.
"""
from __future__ import annotations

from pathlib import Path

from benchmarks.empty_store import copy_empty_store


def seed_store(db: Path, cwd: Path | None = None) -> Path:
    """Put an empty MLflow store at ``db`` unless a file is there, as the first hx-run launched in
    ``cwd`` (default: ``db``'s folder) would create it; returns ``db``."""
    if not db.exists():
        copy_empty_store(db, cwd)
    return db
