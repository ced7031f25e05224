"""Which code a job runs and whether it is a commit's (hx.core.code_version), the run's git_commit
record, and the study runner's refusal of dirty code. Every test works in a clone of this repository
(``git clone --shared``: a second), so that the checkout's own state, which others edit, never
decides an outcome; none starts a job."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from hx.core import code_version
from hx.core.code_version import CodeError
from hx.run.provenance import git_commit

REPO = Path(__file__).resolve().parent.parent
TINY = ("name: tiny\nexport: results/tiny\ncommon: [scale=smoke, experiment.episodes=1]\n"
        "groups:\n  - name: g\n    grid: {env: [chain], seed: [0], method: [random]}\n")


@pytest.fixture
def clone(tmp_path: Path) -> Path:
    """A clean clone of this repository's HEAD."""
    path = tmp_path / "clone"
    subprocess.run(["git", "clone", "--quiet", "--shared", str(REPO), str(path)], check=True)
    return path


def head(repo: Path) -> str:
    return subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True,
                          check=True).stdout.strip()


def test_dirty_means_a_change_to_the_code_tracked_or_new_and_nothing_else(clone):
    sha = head(clone)
    assert git_commit(clone / "hx" / "run") == sha and code_version.code_changes(clone) == []
    (clone / "README.md").write_text("edited\n")  # docs, results, studies, tests: not what a job runs
    (clone / "results" / "x.json").write_text("{}")
    assert git_commit(clone / "hx" / "run") == sha
    (clone / "conf" / "method" / "made_up.yaml").write_text("name: made_up\n")  # new, reachable as method=made_up
    assert git_commit(clone / "hx" / "run") == f"{sha}-dirty"
    assert code_version.code_changes(clone) == ["?? conf/method/made_up.yaml"]
    (clone / "conf" / "method" / "made_up.yaml").unlink()
    with (clone / "hx" / "envs" / "chain.py").open("a") as f:
        f.write("# an edit\n")
    assert code_version.code_changes(clone) == [" M hx/envs/chain.py"]
    assert git_commit(clone / "hx" / "run") == f"{sha}-dirty"


def test_a_copy_of_hx_that_the_checkout_ignores_is_no_commit_and_gits_variables_do_not_redirect(clone, monkeypatch):
    installed = clone / ".venv" / "lib" / "site-packages" / "hx" / "run"  # .venv/ is in .gitignore
    installed.mkdir(parents=True)
    (installed / "provenance.py").write_text("# an installed copy\n")
    assert git_commit(installed) == "unknown"  # not the checkout's HEAD: that is not the code imported
    assert git_commit(clone.parent) == "unknown"  # no repository at all
    monkeypatch.setenv("GIT_DIR", str(REPO / ".git"))  # a hook's or a shell's: another repository
    monkeypatch.setenv("GIT_WORK_TREE", str(REPO))
    assert git_commit(clone / "hx" / "run") == head(clone)


def test_a_commit_is_resolved_to_its_full_sha_and_a_dirty_label_or_unknown_name_is_refused(clone):
    sha = head(clone)
    assert code_version.resolve_commit(clone, sha[:9]) == sha
    assert code_version.resolve_commit(clone, "HEAD") == sha
    with pytest.raises(CodeError, match=r"--code 'nope': not a commit of the repository at .*expected a commit"):
        code_version.resolve_commit(clone, "nope", "--code")
    with pytest.raises(CodeError, match=r"a '-dirty' label .* that code is in no commit, so it cannot be run"):
        code_version.resolve_commit(clone, f"{sha}-dirty")


def test_a_jobs_hx_is_the_worktrees_and_an_edited_worktree_is_refused(clone, tmp_path):
    sha = head(clone)
    tree = code_version.worktree(clone, sha, tmp_path / "code")
    assert tree == tmp_path / "code" / sha[:12]
    env = code_version.job_env(tree)
    assert env["OMP_NUM_THREADS"] == "1" and env["PYTHONPATH"].split(":")[0] == str(tree)
    # asked of a process started as the jobs are (another directory than this checkout)
    assert code_version.imported_hx(env, tmp_path) == (tree / "hx").resolve()
    assert code_version.clean_code(env, tmp_path, expected=tree) == sha
    with pytest.raises(CodeError, match=r"not from the worktree .* something on the path shadows it"):
        code_version.clean_code(env, tmp_path, expected=clone)
    assert code_version.worktree(clone, sha, tmp_path / "code") == tree  # reused
    (tree / "conf" / "scale" / "smoke.yaml").write_text("edited: true\n")
    with pytest.raises(CodeError) as refused:
        code_version.worktree(clone, sha, tmp_path / "code")
    said = str(refused.value)
    assert f"the worktree {tree} of commit {sha[:12]} has changes to its code" in said
    assert "M conf/scale/smoke.yaml" in said and f"worktree remove --force {tree}" in said


def _runner(clone: Path, tmp_path: Path, *extra: str, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    """``study run`` of the clone's tiny study: the runner is this checkout's (run from here); its jobs
    would import hx from ``pythonpath`` (or from what this interpreter imports)."""
    (clone / "studies" / "tiny.yaml").write_text(TINY)
    env = {**code_version.job_env(None), **({"PYTHONPATH": str(pythonpath)} if pythonpath else {})}
    command = [sys.executable, "-m", "hx.study", "run", str(clone / "studies" / "tiny.yaml"),
               "--work", str(tmp_path / "work"), *extra]
    return subprocess.run(command, capture_output=True, text=True, timeout=120, cwd=REPO, env=env)


def test_the_study_runner_refuses_to_start_jobs_from_a_checkout_with_uncommitted_code(clone, tmp_path):
    with (clone / "hx" / "envs" / "chain.py").open("a") as f:
        f.write("# an uncommitted edit\n")
    out = _runner(clone, tmp_path, pythonpath=clone)
    assert out.returncode == 2, out.stdout + out.stderr
    said = out.stderr
    assert f"the jobs would run the code of the checkout {clone.resolve()}, which has uncommitted changes" in said
    assert "M hx/envs/chain.py" in said and f"'{head(clone)[:7]}...-dirty'" in said
    assert "git stash -u" in said and "--code COMMIT" in said
    assert not (tmp_path / "work" / "tiny" / "g").exists()  # no job started
    assert not (clone / "results" / "tiny").exists()


def test_the_study_runner_refuses_an_edited_worktree_of_its_code_commit(clone, tmp_path):
    sha = head(clone)
    tree = code_version.worktree(clone, sha, tmp_path / "work" / "code")  # as --code HEAD made it
    with (tree / "hx" / "envs" / "chain.py").open("a") as f:
        f.write("# edited where it should not be\n")
    out = _runner(clone, tmp_path, "--code", "HEAD")
    assert out.returncode == 2, out.stdout + out.stderr
    assert f"the worktree {tree} of commit {sha[:12]} has changes to its code" in out.stderr
    assert "M hx/envs/chain.py" in out.stderr and "worktree remove --force" in out.stderr
    assert not (tmp_path / "work" / "tiny" / "g").exists()
    out = _runner(clone, tmp_path, "--code", f"{sha}-dirty")
    assert out.returncode == 2 and "--code" in out.stderr and "'-dirty' label" in out.stderr
