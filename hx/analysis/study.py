"""A study: a named list of hx-run jobs whose results are exported into the repository as they finish.

A study file (``studies/<name>.yaml``) lists groups of jobs; each group is a grid of overrides
(every combination is one job) plus overrides common to the group and to the study:

    name: fidelity2
    export: results/fidelity2          # relative to the study file's repository root
    common: [scale=small]
    groups:
      - name: antmaze
        grid: {env: [antmaze], method: [ours, max, disagreement], seed: [0, 1, 2]}
      - name: antmaze_raw_states
        grid: {env: [antmaze], method: [ours, max], seed: [0, 1, 2]}
        overrides: [policy.agent.normalize_states=false]

``python -m hx.analysis.study run studies/fidelity2.yaml --work DIR`` runs the jobs that have no
export yet, ``--jobs`` at a time (each with ``OMP_NUM_THREADS=1``), each in ``DIR/<job>`` with the
store ``DIR/mlflow.db``; a job stopped mid-way resumes from its checkpoint when the same command
runs again on the same machine. Each finished job is exported to ``<export>/<job>.json``
(hx.analysis.export), which is what survives a new machine. ``status`` lists done and missing jobs.
"""
from __future__ import annotations

import argparse
import itertools
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from hx.analysis.export import export_run


@dataclass(frozen=True)
class Job:
    """One hx-run job of a study: its name (``<group>/<env>-<method>-s<seed>``) and its overrides."""

    name: str
    overrides: tuple[str, ...]


@dataclass
class Study:
    name: str
    export: Path
    jobs: list[Job]

    def exported(self, job: Job) -> Path:
        return self.export / f"{job.name}.json"

    def missing(self) -> list[Job]:
        return [job for job in self.jobs if not self.exported(job).is_file()]


def _job_name(group: str, values: dict[str, object]) -> str:
    head = [str(values[k]) for k in ("env", "method") if k in values]
    rest = [f"{k.split('.')[-1]}{values[k]}" for k in values if k not in ("env", "method", "seed")]
    tail = [f"s{values['seed']}"] if "seed" in values else []
    return f"{group}/{'-'.join(head + rest + tail)}"


def load_study(path: Path, root: Path | None = None) -> Study:
    """The study in ``path``; ``export`` is relative to ``root`` (default: the file's parent's parent)."""
    spec = yaml.safe_load(Path(path).read_text())
    for key in ("name", "export", "groups"):
        if key not in spec:
            raise ValueError(f"{path}: study key {key!r} is missing (expected name, export, groups)")
    root = Path(path).resolve().parent.parent if root is None else Path(root)
    common = [str(o) for o in spec.get("common", [])]
    jobs: list[Job] = []
    for group in spec["groups"]:
        grid = group.get("grid") or {}
        keys = list(grid)
        for combo in itertools.product(*(grid[k] for k in keys)):
            values = dict(zip(keys, combo))
            overrides = [f"{k}={v}" for k, v in values.items()] + common + [str(o) for o in group.get("overrides", [])]
            jobs.append(Job(_job_name(group["name"], values), tuple(overrides)))
    names = [j.name for j in jobs]
    doubled = sorted({n for n in names if names.count(n) > 1})
    if doubled:
        raise ValueError(f"{path}: jobs named twice: {doubled}")
    return Study(spec["name"], root / spec["export"], jobs)


def _hx_run() -> str:
    found = Path(sys.executable).with_name("hx-run")
    return str(found) if found.exists() else "hx-run"


def _start(job: Job, work: Path) -> subprocess.Popen:
    run_dir = work / job.name
    run_dir.mkdir(parents=True, exist_ok=True)
    command = [_hx_run(), *job.overrides, f"hydra.run.dir={run_dir}", f"tracking.uri=sqlite:///{work / 'mlflow.db'}"]
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    log = open(work / f"{job.name}.log", "a")  # noqa: SIM115 - closed with the process
    return subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env)


def _export(study: Study, job: Job, work: Path) -> Path:
    from mlflow.tracking import MlflowClient

    run_id = (work / job.name / "hx" / "mlflow_run_id").read_text().strip()
    client = MlflowClient(tracking_uri=f"sqlite:///{work / 'mlflow.db'}")
    path = study.exported(job)
    export_run(client, run_id, path, job=job.name, overrides=list(job.overrides))
    return path


def run_study(study: Study, work: Path, jobs: int = 2, only: str | None = None) -> int:
    """Run the study's missing jobs ``jobs`` at a time, exporting each as it finishes; the number failed."""
    pending = [j for j in study.missing() if only is None or j.name.startswith(only)]
    total, failed = len(pending), 0
    print(f"[study] {study.name}: {len(study.jobs) - len(study.missing())} of {len(study.jobs)} jobs exported "
          f"in {study.export}; running {total}{f' matching {only!r}' if only else ''}, {jobs} at a time, in {work}",
          flush=True)
    running: dict[Job, tuple[subprocess.Popen, float]] = {}
    done = 0
    while pending or running:
        while pending and len(running) < jobs:
            job = pending.pop(0)
            running[job] = (_start(job, work), time.time())
            print(f"[study] started {job.name}: hx-run {' '.join(job.overrides)}", flush=True)
        time.sleep(5)
        for job, (proc, began) in list(running.items()):
            if proc.poll() is None:
                continue
            del running[job]
            done += 1
            minutes = (time.time() - began) / 60
            if proc.returncode == 0:
                path = _export(study, job, work)
                print(f"[study] {done}/{total} {job.name} finished in {minutes:.1f} min; exported to {path}", flush=True)
            else:
                failed += 1
                print(f"[study] {done}/{total} {job.name} FAILED (exit {proc.returncode}) after {minutes:.1f} min; "
                      f"its log: {work / job.name}.log", flush=True)
    print(f"[study] {study.name}: {total - failed} of {total} jobs finished, {failed} failed; exports in {study.export}",
          flush=True)
    return failed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hx.analysis.study", description=__doc__.split("\n")[0])
    parser.add_argument("command", choices=["run", "status"])
    parser.add_argument("study", type=Path, help="the study file, e.g. studies/fidelity2.yaml")
    parser.add_argument("--work", type=Path, default=Path.home() / "hx-studies",
                        help="where the jobs' output directories and MLflow store go (outside the checkout)")
    parser.add_argument("--jobs", type=int, default=2, help="jobs at a time (default 2)")
    parser.add_argument("--only", default=None, help="run only the jobs whose name starts with this")
    args = parser.parse_args(argv)
    study = load_study(args.study)
    if args.command == "status":
        missing = set(study.missing())
        for job in study.jobs:
            print(f"{'missing ' if job in missing else 'exported'} {job.name}")
        print(f"{len(study.jobs) - len(missing)} of {len(study.jobs)} exported in {study.export}")
        return 0
    work = args.work / study.name
    work.mkdir(parents=True, exist_ok=True)
    return 1 if run_study(study, work, args.jobs, args.only) else 0


if __name__ == "__main__":
    sys.exit(main())
