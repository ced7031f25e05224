"""``python -m hx.study run|status|commands|export|reexport STUDY_FILE``: the study runner's command line
(what each command does: :mod:`hx.study`)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hx.core import code_version
from hx.study.estimate import time_left
from hx.study.exporting import export_from_store, reexport
from hx.study.processes import StudyStopped
from hx.study.runner import run_study
from hx.study.snapshot import code_snapshot
from hx.study.state import job_state
from hx.study.study_file import Study, group_commands, load_study


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m hx.study",
        description="A study: a named list of hx-run jobs whose results are exported into the repository as they "
        "finish.")
    parser.add_argument(
        "command",
        choices=["run", "status", "commands", "export", "reexport"],
        help="run the missing jobs here; status; commands: one hx-run -m per group (for a "
        "cluster); export: the missing jobs from the runs of --uri; reexport: rewrite "
        "the exports of the jobs whose run directories are under --work",
    )
    parser.add_argument("study", type=Path, help="the study file, e.g. studies/fidelity2.yaml")
    parser.add_argument(
        "--work",
        type=Path,
        default=Path.home() / "hx-studies",
        help="where the jobs' output directories and MLflow store go (outside the checkout)",
    )
    parser.add_argument("--jobs", type=int, default=2, help="jobs at a time (default 2)")
    parser.add_argument("--only", default=None, help="run only the jobs whose name starts with this")
    parser.add_argument("--seeds-first", action="store_true",
                        help="run: every group's seed 0 before any seed 1, and so on, so that every group has its "
                        "first seeds soonest (a verdict needs two a side; default: the study file's order)")
    parser.add_argument("--scale", default=None, help="commands: the scale to sweep at (default: the study's)")
    parser.add_argument("--launcher", default=None, help="commands: a hydra/launcher option (slurm, ray, local)")
    parser.add_argument("--uri", default=None, help="export: the MLflow store the cluster's runs went to")
    parser.add_argument("--code", default=None, metavar="COMMIT",
                        help="run: the jobs import hx from a git worktree of this commit (made under --work), "
                        "so this checkout can change while they run; the exports still come here")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    study = load_study(args.study)
    if args.command == "commands":
        print("\n".join(group_commands(args.study, args.scale, args.launcher)))
        return 0
    if args.command == "export":
        if not args.uri:
            parser.error("export needs --uri, the store the runs went to")
        written = export_from_store(study, args.uri)
        print(f"[study] exported {len(written)} jobs from {args.uri}; {len(study.missing())} still missing")
        return 0
    work = args.work / study.name
    if args.command == "status":
        return _status(study, work, args.jobs)
    if args.command == "reexport":
        print(f"[study] re-exported {len(reexport(study, work))} jobs from {work}")
        return 0
    work.mkdir(parents=True, exist_ok=True)
    return _run(args, study, work)


def _status(study: Study, work: Path, jobs: int) -> int:
    """``status``: each job exported or where it stands in ``work``, and the time the rest will take."""
    missing = set(study.missing())
    width = max(len(job.name) for job in study.jobs)
    for job in study.jobs:
        print(f"{job.name:<{width}}  {job_state(job, work) if job in missing else 'exported'}")
    print(f"{len(study.jobs) - len(missing)} of {len(study.jobs)} exported in {study.export}; "
          f"the others' directories are looked for in {work}")
    print(time_left(study, jobs, work))
    return 0


def _run(args: argparse.Namespace, study: Study, work: Path) -> int:
    """``run``: the missing jobs, with the code of ``--code`` if given, once that code is found clean (the
    checkout's, or the worktree's); the exit status (2: refused)."""
    try:
        code = code_snapshot(args.study.resolve().parent.parent, args.code, args.work / "code") if args.code else None
    except code_version.CodeError as bad:
        print(f"[study] refused: {bad}", file=sys.stderr, flush=True)
        return 2

    def check_code() -> None:
        commit = code_version.clean_code(code_version.job_env(code), work, expected=code)
        print(f"[study] the jobs run the code of commit {commit[:12]}"
              f"{f' from the worktree {code}' if code is not None else ''}", flush=True)

    try:
        return 1 if run_study(study, work, args.jobs, args.only, code, args.seeds_first, check_code) else 0
    except code_version.CodeError as bad:
        print(f"[study] refused: {bad}", file=sys.stderr, flush=True)
        return 2
    except StudyStopped as stopped:
        return 128 + stopped.signum
