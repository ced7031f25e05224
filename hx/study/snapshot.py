"""The code a study's jobs import: this interpreter's hx (a checkout, or a snapshot on PYTHONPATH), or,
with ``--code COMMIT``, a git worktree of that commit, so that the checkout can change while they run."""
from __future__ import annotations

import sys
from pathlib import Path

from hx.core import code_version


def hx_run_command() -> list[str]:
    """hx-run as this interpreter's ``python -m hx.cli``: the jobs import the same hx as the runner
    (a checkout or snapshot on PYTHONPATH), whatever console script an installed venv holds."""
    return [sys.executable, "-m", "hx.cli"]


def code_snapshot(repo: Path, rev: str, where: Path) -> Path:
    """A git worktree of ``repo`` at commit ``rev`` under ``where`` (made once, reused after): the code a
    study's jobs import with ``--code``, so that the checkout can change while they run and each run
    records that commit, clean. :class:`~hx.core.code_version.CodeError` for a name git does not
    resolve, and for a worktree found at another commit or with its code edited."""
    return code_version.worktree(repo, code_version.resolve_commit(repo, rev, "--code"), where)
