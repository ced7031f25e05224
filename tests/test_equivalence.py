"""The equivalence command (hx.run.equivalence): two runs compared on every metric history, param and
tag but what differs by construction (hx.run.run_diff); its refusals; and, end to end in a clone of
this repository, a record of two commits that differ in a comment (identical) and of two whose smoke
config differs (the difference listed)."""
from __future__ import annotations

import json
import subprocess
from datetime import datetime
from pathlib import Path

import pytest
from forked_cli import run_module
from store_template import seed_store

from hx.run import equivalence
from hx.run.run_diff import EXCLUDED_PARAMS, EXCLUDED_TAGS, LoggedRun, differences

REPO = Path(__file__).resolve().parent.parent
HEX40 = "0123456789abcdef" * 2 + "01234567"


def logged(metrics=None, params=None, tags=None) -> LoggedRun:
    return LoggedRun(params={"seed": "0", "tracking.uri": "sqlite:////a/mlflow.db", **(params or {})},
                     tags={"git_commit": "a" * 40, "hx.output_dir": "/a/run",
                           "overrides": "env=chain seed=0 tracking.uri=sqlite:////a/mlflow.db", **(tags or {})},
                     metrics={"coverage": [(250, 0.1), (500, 0.5)], **(metrics or {})})


def test_runs_that_differ_only_where_they_must_are_identical_and_every_other_difference_is_named():
    a = logged()
    b = LoggedRun(params={**a.params, "tracking.uri": "sqlite:////b/mlflow.db"},
                  tags={**a.tags, "git_commit": "b" * 40, "hx.output_dir": "/b/run",
                        "overrides": "env=chain seed=0 tracking.uri=sqlite:////b/mlflow.db"},
                  metrics=dict(a.metrics))
    assert {"git_commit", "mlflow.source.git.commit", "hx.output_dir"} <= set(EXCLUDED_TAGS)
    assert set(EXCLUDED_PARAMS) == {"tracking.uri"}
    assert differences("chain/ours", a, b, ("aaaaaaa", "bbbbbbb")) == []
    nan = logged(metrics={"loss": [(1, float("nan"))]})
    assert differences("c/m", nan, logged(metrics={"loss": [(1, float("nan"))]}), ("a", "b")) == []

    other = logged(metrics={"coverage": [(250, 0.2), (500, 0.6)], "extra": [(1, 1.0)]},
                   params={"seed": "1"}, tags={"overrides": "env=chain seed=1 tracking.uri=x", "hx.resumed_from": "s"})
    assert differences("acrobot/ours", a, other, ("aaaaaaa", "bbbbbbb")) == [
        "acrobot/ours: metric coverage step 250: 0.1 vs 0.2 (1 more points differ)",
        "acrobot/ours: metric extra: only under bbbbbbb",
        "acrobot/ours: param seed: 0 vs 1",
        "acrobot/ours: tag hx.resumed_from: (absent) vs s",
        "acrobot/ours: tag overrides: env=chain seed=0 vs env=chain seed=1",
    ]
    longer = logged(metrics={"coverage": [(250, 0.1), (500, 0.5), (750, 0.9)]})
    assert differences("c/m", a, longer, ("a", "b")) == [
        "c/m: metric coverage: equal over the first 2 points (2 points vs 3)"]
    shifted = logged(metrics={"coverage": [(250, 0.1), (600, 0.5)]})
    assert differences("c/m", a, shifted, ("a", "b")) == [
        "c/m: metric coverage point 1: 0.5 at step 500 vs 0.5 at step 600"]
    assert differences("c/m", a, logged(metrics={"coverage": [(250, 0.1), (500, 0.5000000000000001)]}),
                       ("a", "b")) == ["c/m: metric coverage step 500: 0.5 vs 0.5000000000000001"]  # exactly


@pytest.fixture(scope="module")
def clone(tmp_path_factory) -> dict:
    """A clone of this repository with three commits on its HEAD: ``base``; ``comment``, which adds a
    comment to a module; ``episodes``, which changes scale=smoke's episodes from 2 to 1."""
    path = tmp_path_factory.mktemp("equivalence") / "clone"
    subprocess.run(["git", "clone", "--quiet", "--shared", str(REPO), str(path)], check=True)
    git = ["git", "-C", str(path), "-c", "user.name=t", "-c", "user.email=t@t"]

    def sha() -> str:
        return subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()

    commits = {"base": sha()}
    with (path / "hx" / "envs" / "chain.py").open("a") as f:
        f.write("# a comment changes no behaviour\n")
    subprocess.run([*git, "commit", "--quiet", "-am", "a comment"], check=True)
    commits["comment"] = sha()
    smoke = path / "conf" / "scale" / "smoke.yaml"
    assert "experiment:\n  episodes: 2\n" in smoke.read_text()
    smoke.write_text(smoke.read_text().replace("experiment:\n  episodes: 2\n", "experiment:\n  episodes: 1\n"))
    subprocess.run([*git, "commit", "--quiet", "-am", "one episode at smoke"], check=True)
    commits["episodes"] = sha()
    return {"path": path, "work": path.parent / "work", **commits}


def refused(clone: dict, capsys, *args: str) -> str:
    assert equivalence.main([*args, "--repo", str(clone["path"]), "--work", str(clone["work"])]) == 2
    return capsys.readouterr().err


def test_unknown_and_dirty_commits_one_commit_twice_and_unknown_cases_are_refused_before_any_run(clone, capsys):
    base = clone["base"]
    assert "commit 'nope': not a commit of the repository" in refused(clone, capsys, "nope", base,
                                                                         "--cases", "chain/ours")
    assert "a '-dirty' label" in refused(clone, capsys, f"{base}-dirty", base, "--cases", "chain/ours")
    assert "are one commit" in refused(clone, capsys, base[:8], base, "--cases", "chain/ours")
    said = refused(clone, capsys, base, clone["comment"], "--cases", "chain/nope")
    assert f"--cases 'chain/nope': commit {base[:12]} has no conf/method/nope.yaml" in said and "ours" in said
    assert "expected <env>/<method>" in refused(clone, capsys, base, clone["comment"], "--cases", "ours")
    assert not list(clone["work"].glob("*/*.log"))  # no job started


def test_an_edited_worktree_is_refused_with_what_changed(clone, capsys, tmp_path):
    from hx.core import code_version

    work = tmp_path / "work"
    tree = code_version.worktree(clone["path"], clone["base"], work / "code")
    (tree / "hx" / "envs" / "made_up.py").write_text("x = 1\n")
    assert equivalence.main([clone["base"], clone["comment"], "--cases", "chain/ours", "--repo",
                             str(clone["path"]), "--work", str(work)]) == 2
    said = capsys.readouterr().err
    assert "has changes to its code" in said and "?? hx/envs/made_up.py" in said


def _command(clone: dict, a: str, b: str, *cases: str) -> subprocess.CompletedProcess:
    for sha in (a, b):  # each commit's store, migrated once per test process (tests/store_template.py)
        seed_store(clone["work"] / sha[:12] / "mlflow.db")
    args = [a, b, "--cases", *cases, "--work", str(clone["work"]), "--repo", str(clone["path"])]
    # the command is this checkout's, forked off the tests' server (tests/forked_cli.py), which has MLflow
    # imported; the commits are the clone's, and each job is a fresh hx-run that imports its commit's hx
    return run_module("hx.run.equivalence", args, cwd=REPO, timeout=600)


def _store_commits(clone: dict, sha: str) -> set[str]:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{clone['work'] / sha[:12] / 'mlflow.db'}")
    runs = client.search_runs([e.experiment_id for e in client.search_experiments()])
    return {r.data.tags["git_commit"] for r in runs}


@pytest.mark.slow  # starts two hx-run jobs
def test_two_commits_that_differ_in_a_comment_get_a_record_that_says_identical(clone):
    # chain/random: the command is what is tested, not a method; its jobs are the cheapest of the chain's
    base, comment = clone["base"], clone["comment"]
    out = _command(clone, base[:10], "HEAD~1", "chain/random")  # HEAD~1 is the comment's commit
    assert out.returncode == 0, out.stdout + out.stderr
    path = clone["path"] / "results" / "equivalence" / f"{base[:7]}-{comment[:7]}.json"
    assert f"chain/random: running under {base[:7]} and {comment[:7]}" in out.stdout
    assert "chain/random: identical (4 metrics" in out.stdout and f"the record: {path}" in out.stdout
    data = json.loads(path.read_text())
    assert list(data) == ["format", "commits", "cases", "identical", "differences", "command", "made"]
    assert data["format"] == 1 and data["commits"] == [base, comment] and data["cases"] == ["chain/random"]
    assert data["identical"] is True and data["differences"] == []
    assert data["command"] == (f"python -m hx.run.equivalence {base[:10]} 'HEAD~1' --cases chain/random "
                               f"--work {clone['work']} --repo {clone['path']}")
    assert datetime.fromisoformat(data["made"]).tzinfo is not None
    # each job imported its own commit's hx from its worktree, clean
    assert _store_commits(clone, base) == {base} and _store_commits(clone, comment) == {comment}


@pytest.mark.slow  # starts two hx-run jobs
def test_a_changed_config_default_gives_a_record_that_lists_the_difference(clone):
    comment, episodes = clone["comment"], clone["episodes"]
    out = _command(clone, comment, episodes, "chain/random")
    assert out.returncode == 1, out.stdout + out.stderr
    data = json.loads((clone["path"] / "results" / "equivalence" / f"{comment[:7]}-{episodes[:7]}.json").read_text())
    assert data["identical"] is False and data["cases"] == ["chain/random"]
    found = data["differences"]
    assert "chain/random: param experiment.episodes: 2 vs 1" in found
    assert "chain/random: metric transitions_explored: equal over the first 1 points (2 points vs 1)" in found
    assert all(line.startswith("chain/random: ") for line in found)
    assert f"{len(found)} differences" in out.stdout
