"""Whether two commits behave identically for some methods: ``python -m hx.run.equivalence A B --cases
chain/ours acrobot/max``.

Each case (``<env>/<method>``) runs as ``hx-run env=<env> method=<method> scale=smoke seed=0`` under
both commits: each commit from a clean git worktree of its own (made once under ``--work``/code, the
study runner's worktrees), imported first on ``PYTHONPATH`` (each job records its commit, and a job
whose record is not that commit, clean, is an error: it imported other code), ``OMP_NUM_THREADS=1``,
each commit's runs in an MLflow store of their own. The two runs of a case are then compared on every
metric history, param and tag (:mod:`hx.run.run_diff` says what is left out and why), and one record
goes to ``results/equivalence/<a7>-<b7>.json``::

    {"format": 1, "commits": ["<40-hex a>", "<40-hex b>"], "cases": ["acrobot/max", "chain/ours"],
     "identical": true, "differences": [], "command": "python -m hx.run.equivalence ...",
     "made": "2027-01-05T10:00:00+00:00"}

A claim whose runs come from both commits may then count them as one version for those methods
(docs/claims_study.md). A name git does not resolve, a ``-dirty`` label, one commit given twice, a
worktree that was edited and a case a commit has no config for are refused (exit 2) before any run;
a job that fails stops the command (exit 1, no record). Exit 0: identical; 1: differences recorded.
"""
from __future__ import annotations

import argparse
import json
import re
import shlex
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from hx.core import code_version
from hx.core.code_version import CodeError
from hx.run import run_diff

FORMAT = 1
#: What every case runs at: the smallest sizes, one seed.
SETTING = ("scale=smoke", "seed=0")
CASE = re.compile(r"([A-Za-z0-9_]+)/([A-Za-z0-9_]+)")


class CaseFailed(RuntimeError):
    """A case's job did not finish, or did not run the code it was given."""


@dataclass(frozen=True)
class Side:
    """One commit's side of the comparison: its full sha, its worktree, and where its runs go."""

    sha: str
    tree: Path
    work: Path

    @property
    def store(self) -> str:
        return f"sqlite:///{self.work / 'mlflow.db'}"

    def run_dir(self, case: str) -> Path:
        return self.work / case.replace("/", "-")


def parse_cases(cases: list[str]) -> list[str]:
    """The cases, sorted and once each; ValueError naming a case that is not ``<env>/<method>``."""
    for case in cases:
        if not CASE.fullmatch(case):
            raise CodeError(f"--cases {case!r} is not allowed: expected <env>/<method>, e.g. chain/ours")
    return sorted(set(cases))


def check_configs(side: Side, cases: list[str]) -> None:
    """Refuse a case whose env or method the commit has no config file for."""
    for case in cases:
        for group, name in zip(("env", "method"), case.split("/"), strict=True):
            if not (side.tree / "conf" / group / f"{name}.yaml").is_file():
                known = sorted(p.stem for p in (side.tree / "conf" / group).glob("*.yaml"))
                raise CodeError(f"--cases {case!r}: commit {side.sha[:12]} has no conf/{group}/{name}.yaml "
                                f"(its {group} options: {', '.join(known)})")


def sides(repo: Path, revs: tuple[str, str], work: Path) -> tuple[Side, Side]:
    """Both commits resolved, each in a clean worktree whose hx a job imports; CodeError otherwise."""
    shas = [code_version.resolve_commit(repo, rev, "commit") for rev in revs]
    if shas[0] == shas[1]:
        raise CodeError(f"{revs[0]!r} and {revs[1]!r} are one commit ({shas[0][:12]}): there is nothing to compare")
    work.mkdir(parents=True, exist_ok=True)
    made = []
    for sha in shas:
        tree = code_version.worktree(repo, sha, work / "code")
        imports = code_version.clean_code(code_version.job_env(tree), work, expected=tree)
        if imports != sha:
            raise CodeError(f"the worktree {tree} of {sha[:12]} imports the code of {imports[:12]}")
        made.append(Side(sha, tree, work / sha[:12]))
    return made[0], made[1]


def _start(side: Side, case: str) -> subprocess.Popen:
    """The case's job under ``side``'s code, in a fresh directory (a run left there by an earlier call
    would be reported as finished, or resumed, instead of run)."""
    env, method = case.split("/")
    run_dir = side.run_dir(case)
    shutil.rmtree(run_dir, ignore_errors=True)
    run_dir.mkdir(parents=True)
    command = [sys.executable, "-m", "hx.cli", f"env={env}", f"method={method}", *SETTING,
               f"hydra.run.dir={run_dir}", f"tracking.uri={side.store}"]
    log = open(run_dir.with_suffix(".log"), "w")  # closed with the process
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, cwd=run_dir,
                            env=code_version.job_env(side.tree))


def _finished(side: Side, case: str, proc: subprocess.Popen) -> run_diff.LoggedRun:
    """The run the case's job logged under ``side``, checked: it finished, from ``side``'s clean code."""
    from mlflow.tracking import MlflowClient

    log = side.run_dir(case).with_suffix(".log")
    if proc.returncode != 0:
        tail = "\n    ".join(log.read_text(errors="replace").strip().splitlines()[-8:])
        raise CaseFailed(f"{case} under {side.sha[:12]} failed (exit {proc.returncode}); its log {log} "
                         f"ends:\n    {tail}")
    run_id = (side.run_dir(case) / "hx" / "mlflow_run_id").read_text().strip()
    logged = run_diff.read_logged(MlflowClient(tracking_uri=side.store), run_id)
    if logged.tags.get("git_commit") != side.sha:
        raise CaseFailed(f"{case} under {side.sha[:12]} recorded git_commit {logged.tags.get('git_commit')!r}: the "
                         f"job did not run the clean code of {side.tree}")
    return logged


def run_cases(a: Side, b: Side, cases: list[str], jobs: int = 2) -> list[str]:
    """Every case under both sides, ``jobs`` processes at a time; the differences found, case by case."""
    tasks = [(case, side) for case in cases for side in (a, b)]
    running: dict[tuple[str, Side], subprocess.Popen] = {}
    logged: dict[tuple[str, Side], run_diff.LoggedRun] = {}
    found: list[str] = []
    try:
        while tasks or running:
            while tasks and len(running) < jobs:
                case, side = tasks.pop(0)
                if side is a:
                    print(f"[equivalence] {case}: running under {a.sha[:7]} and {b.sha[:7]}", flush=True)
                running[case, side] = _start(side, case)
            time.sleep(0.2)
            for key, proc in list(running.items()):
                if proc.poll() is not None:
                    del running[key]
                    logged[key] = _finished(key[1], key[0], proc)
            for case in [c for c in cases if (c, a) in logged and (c, b) in logged]:
                run_a, run_b = logged.pop((case, a)), logged.pop((case, b))
                said = run_diff.differences(case, run_a, run_b, (a.sha[:7], b.sha[:7]))
                found += said
                print(f"[equivalence] {case}: " + (f"{len(said)} differences, the first: {said[0]}" if said
                                                   else f"identical ({run_diff.compared(run_a)})"), flush=True)
    finally:
        for proc in running.values():
            proc.terminate()
    return found


def record(a: Side, b: Side, cases: list[str], found: list[str], command: str) -> dict:
    """The record of one comparison (the module docstring's format)."""
    return {"format": FORMAT, "commits": [a.sha, b.sha], "cases": sorted(cases), "identical": not found,
            "differences": found, "command": command,
            "made": datetime.now(timezone.utc).isoformat(timespec="seconds")}


def write_record(data: dict, out: Path) -> Path:
    """``data`` as ``out/<a7>-<b7>.json``; the path."""
    path = out / f"{data['commits'][0][:7]}-{data['commits'][1][:7]}.json"
    out.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1) + "\n")
    return path


def _repo(given: Path | None) -> Path:
    where = given if given is not None else Path.cwd()
    top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=where, capture_output=True, text=True,
                         env=code_version.git_env(), check=False)
    if top.returncode != 0:
        raise CodeError(f"{where} is not inside a git checkout: run this in hx's checkout or give --repo")
    return Path(top.stdout.strip())


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    parser = argparse.ArgumentParser(prog="python -m hx.run.equivalence", description=__doc__.split("\n")[0])
    parser.add_argument("commits", nargs=2, metavar="COMMIT", help="the two commits (a sha, a branch, a tag)")
    parser.add_argument("--cases", nargs="+", required=True, metavar="ENV/METHOD", help="e.g. chain/ours acrobot/max")
    parser.add_argument("--work", type=Path, default=Path.home() / "hx-studies" / "equivalence",
                        help="where the worktrees, the runs and their stores go (outside the checkout)")
    parser.add_argument("--repo", type=Path, default=None, help="the repository (default: the one around here)")
    parser.add_argument("--out", type=Path, default=None, help="where the record goes (default: <repo>/results/"
                        "equivalence)")
    parser.add_argument("--jobs", type=int, default=2, help="jobs at a time (default 2: both sides of a case)")
    args = parser.parse_args(argv)
    try:
        repo = _repo(args.repo)
        cases = parse_cases(args.cases)
        a, b = sides(repo, tuple(args.commits), args.work.resolve())
        for side in (a, b):
            check_configs(side, cases)
    except CodeError as bad:
        print(f"[equivalence] refused: {bad}", file=sys.stderr, flush=True)
        return 2
    print(f"[equivalence] {a.sha[:12]} vs {b.sha[:12]}: {len(cases)} cases at {' '.join(SETTING)}, "
          f"{args.jobs} jobs at a time, in {args.work}", flush=True)
    try:
        found = run_cases(a, b, cases, max(1, args.jobs))
    except CaseFailed as failed:
        print(f"[equivalence] stopped, no record written: {failed}", file=sys.stderr, flush=True)
        return 1
    command = shlex.join(["python", "-m", "hx.run.equivalence", *argv])
    path = write_record(record(a, b, cases, found, command), args.out or repo / "results" / "equivalence")
    verdict = "identical" if not found else f"{len(found)} differences"
    print(f"[equivalence] {a.sha[:7]} vs {b.sha[:7]} on {', '.join(cases)}: {verdict}; the record: {path}",
          flush=True)
    return 0 if not found else 1


if __name__ == "__main__":
    sys.exit(main())
