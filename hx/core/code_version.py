"""Which code a job runs: the git checkout its ``hx`` is imported from, that checkout's commit, and
whether the code differs from the commit.

"The code" is what a job imports or reads: the paths of :data:`CODE_PATHS` (the package, the config
tree, Hydra's plugin folder). A change there, committed or not, tracked or new, makes the code
*dirty*; a change elsewhere (docs, results, studies, tests) does not change what a job computes and
leaves it clean. One definition serves the run's ``git_commit`` tag (:func:`commit_of`, through
``hx.run.provenance``), the study runner's refusal of dirty code and the equivalence command's.

Every git call runs without the caller's ``GIT_DIR``, ``GIT_WORK_TREE`` and the like
(:func:`git_env`), so that a shell or hook that set them cannot make git answer about another
repository than the one holding the code.
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

#: The paths, relative to a checkout's top, that make up the code a job runs.
CODE_PATHS = ("hx", "conf", "hydra_plugins")
#: Variables that point git at a repository other than the one around the working directory.
GIT_REDIRECTS = ("GIT_DIR", "GIT_WORK_TREE", "GIT_INDEX_FILE", "GIT_OBJECT_DIRECTORY", "GIT_COMMON_DIR",
                 "GIT_NAMESPACE", "GIT_CEILING_DIRECTORIES")
#: A commit's full name.
SHA_LENGTH = 40


class CodeError(ValueError):
    """Code that a job may not run (a dirty tree, a commit git does not know); the message says why and
    what to do."""


def git_env() -> dict[str, str]:
    """This process's environment without the variables that redirect git."""
    return {k: v for k, v in os.environ.items() if k not in GIT_REDIRECTS}


def _git(args: list[str], cwd: str | os.PathLike) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, timeout=30, env=git_env(),
                          check=False)


def checkout_of(where: str | os.PathLike) -> Path | None:
    """The top of the git checkout that tracks files in the directory ``where``; None when ``where``
    is in no repository, or in one that does not track it (an installed copy under an ignored
    ``.venv`` inside a checkout is not that checkout's code)."""
    try:
        top = _git(["rev-parse", "--show-toplevel"], where)
        if top.returncode != 0 or not _git(["ls-files", "--", "."], where).stdout.strip():
            return None
    except (OSError, subprocess.SubprocessError):
        return None
    return Path(top.stdout.strip()).resolve()


def code_changes(root: str | os.PathLike) -> list[str]:
    """The code's changes in the checkout ``root`` against its commit, as ``git status --porcelain``
    lines (``M hx/x.py``, ``?? conf/method/new.yaml``): tracked files changed, staged, deleted or
    renamed, and new files git does not ignore, under :data:`CODE_PATHS`."""
    status = _git(["status", "--porcelain", "--untracked-files=all", "--", *CODE_PATHS], root)
    if status.returncode != 0:
        raise CodeError(f"git status failed in {root}: {status.stderr.strip()}")
    return [line for line in status.stdout.splitlines() if line.strip()]


def head(root: str | os.PathLike) -> str:
    """The commit checked out at ``root``, 40 hex digits."""
    found = _git(["rev-parse", "HEAD"], root)
    if found.returncode != 0:
        raise CodeError(f"{root}: git rev-parse HEAD failed: {found.stderr.strip()}")
    return found.stdout.strip()


def commit_of(where: str | os.PathLike) -> str:
    """The commit of the code in the directory ``where`` (a package's folder), ``<sha>-dirty`` when the
    code differs from it (:func:`code_changes`), ``unknown`` when no checkout tracks ``where``."""
    root = checkout_of(where)
    if root is None:
        return "unknown"
    try:
        return head(root) + ("-dirty" if code_changes(root) else "")
    except (CodeError, OSError, subprocess.SubprocessError):
        return "unknown"


def resolve_commit(repo: str | os.PathLike, rev: str, what: str = "commit") -> str:
    """``rev`` (a sha, a short sha, a branch, a tag, ``HEAD~2``) as the full sha of a commit of the
    repository at ``repo``; :class:`CodeError` for a name git does not resolve, and for a run's
    ``<sha>-dirty`` label, which names code that no commit holds."""
    if rev.endswith("-dirty"):
        raise CodeError(f"{what} {rev!r}: a '-dirty' label is a run's record of uncommitted changes on top of "
                        f"{rev.removesuffix('-dirty')[:12]}; that code is in no commit, so it cannot be run again "
                        "(expected a commit, a branch or a tag)")
    found = _git(["rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}"], repo)
    if found.returncode != 0:
        raise CodeError(f"{what} {rev!r}: not a commit of the repository at {repo} (expected a commit, a branch "
                        "or a tag that git rev-parse resolves)")
    return found.stdout.strip()


def worktree(repo: str | os.PathLike, sha: str, where: Path) -> Path:
    """A git worktree of ``repo`` at commit ``sha`` (full) in ``where / sha[:12]``, made once and reused;
    :class:`CodeError` when the one found there is at another commit or its code was edited."""
    tree = where / sha[:12]
    if not (tree / ".git").exists():
        where.mkdir(parents=True, exist_ok=True)
        made = _git(["worktree", "add", "--detach", str(tree), sha], repo)
        if made.returncode != 0:
            raise CodeError(f"git worktree add {tree} {sha[:12]} failed: {made.stderr.strip()}")
    at = head(tree)
    changes = code_changes(tree)
    if at != sha or changes:
        what = f"is at commit {at[:12]}" if at != sha else "has changes to its code:\n  " + "\n  ".join(changes)
        raise CodeError(f"the worktree {tree} of commit {sha[:12]} {what}\nIt is a copy of that commit made for "
                        f"jobs to import, and nothing should edit it: remove it (git -C {repo} worktree remove "
                        f"--force {tree}) and run again, which makes it anew.")
    return tree


def job_env(tree: Path | None, threads: int = 1) -> dict[str, str]:
    """The environment of a job that imports hx from ``tree`` (first on ``PYTHONPATH``; None: whatever
    this interpreter imports), with ``threads`` threads for the numerical libraries."""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
    if tree is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(tree), *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


def imported_hx(env: dict[str, str], cwd: Path) -> Path:
    """The folder of the ``hx`` package that ``python -m hx.cli``, started by this interpreter with
    ``env`` in ``cwd``, imports: asked of such a process, not guessed from ``sys.path``."""
    probe = subprocess.run([sys.executable, "-c", "import hx, sys; sys.stdout.write(hx.__file__)"], env=env,
                           cwd=cwd, capture_output=True, text=True, timeout=120, check=False)
    if probe.returncode != 0:
        raise CodeError(f"a job's interpreter cannot import hx: {probe.stderr.strip().splitlines()[-1:]}")
    return Path(probe.stdout).resolve().parent


def clean_code(env: dict[str, str], cwd: Path, expected: Path | None = None) -> str:
    """The commit a job started with ``env`` in ``cwd`` runs, after checking that its code is that
    commit's: the hx it imports is tracked by a checkout (``expected``'s, when given) whose code has no
    changes; :class:`CodeError` naming the files and what to do otherwise."""
    package = imported_hx(env, cwd)
    root = checkout_of(package)
    if root is None:
        raise CodeError(f"the jobs would import hx from {package}, which no git checkout tracks (an installed "
                        "copy): their runs would record git_commit 'unknown'. Run from a checkout, or give "
                        "--code COMMIT to run a commit's code from a git worktree.")
    if expected is not None and root != expected.resolve():
        raise CodeError(f"the jobs would import hx from {package}, not from the worktree {expected} they were "
                        "given: something on the path shadows it (PYTHONPATH, a .pth file); unset it and run again")
    changes = code_changes(root)
    if changes:
        listed = "\n  ".join(changes[:20]) + (f"\n  ... and {len(changes) - 20} more" if len(changes) > 20 else "")
        raise CodeError(
            f"the jobs would run the code of the checkout {root}, which has uncommitted changes under "
            f"{', '.join(p + '/' for p in CODE_PATHS)}:\n  {listed}\nTheir runs would record "
            f"'{head(root)[:7]}...-dirty', code that no commit holds, which no claim can cite. Commit the changes "
            "(or stash them: git stash -u) and run again, or run a commit's code from a clean worktree with "
            "--code COMMIT (e.g. --code HEAD).")
    return head(root)
