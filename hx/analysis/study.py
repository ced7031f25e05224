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
        minutes: 15                    # optional: a job's wall time, a guess until one is exported

``python -m hx.analysis.study run studies/fidelity2.yaml --work DIR`` runs the jobs that have no
export yet, ``--jobs`` at a time (each with ``OMP_NUM_THREADS=1``), each in ``DIR/<job>`` with the
store ``DIR/mlflow.db``; a job stopped mid-way resumes from its checkpoint when the same command
runs again on the same machine. Each finished job is exported to ``<export>/<job>.json``
(hx.analysis.export), which is what survives a new machine. ``--code COMMIT`` runs the jobs with the
code of that commit (a git worktree under ``DIR/code``), so that the checkout can be edited while a
long study runs. Before its first job starts, ``run`` asks a job's interpreter which hx it imports and
refuses (exit 2) when that code is not a commit's: the checkout's (without ``--code``) or the
worktree's (with it) has changes under hx/, conf/ or hydra_plugins/ (:mod:`hx.core.code_version`),
or no checkout tracks it. ``status`` says where each job stands (:func:`job_state`) and how long the rest will
take (:func:`time_left`).
On a cluster, ``commands --scale paper --launcher slurm`` prints one ``hx-run -m`` sweep per group,
and ``export --uri <the cluster's store>`` writes the exports of the jobs it finished.
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from hx.analysis.export import export_run, read_export
from hx.core import code_version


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
    minutes: dict[str, float] = field(default_factory=dict)  # a group's guessed wall time per job

    def exported(self, job: Job) -> Path:
        return self.export / f"{job.name}.json"

    def missing(self) -> list[Job]:
        return [job for job in self.jobs if not self.exported(job).is_file()]


def _value(v: object) -> str:
    """A grid value as Hydra's override grammar writes it (YAML's booleans as true / false)."""
    return str(v).lower() if isinstance(v, bool) else str(v)


def _job_name(group: str, values: dict[str, object]) -> str:
    head = [str(values[k]) for k in ("env", "method") if k in values]
    rest = [f"{k.split('.')[-1]}{_value(values[k])}" for k in values if k not in ("env", "method", "seed")]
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
    minutes: dict[str, float] = {}
    for group in spec["groups"]:
        if "minutes" in group:
            if isinstance(group["minutes"], bool) or not isinstance(group["minutes"], int | float) \
                    or group["minutes"] <= 0:
                raise ValueError(f"{path}: group {group.get('name')!r}: minutes={group['minutes']!r} is not "
                                 "allowed: expected a positive number (the wall time of one job, in minutes)")
            minutes[group["name"]] = float(group["minutes"])
        grid = group.get("grid") or {}
        keys = list(grid)
        for combo in itertools.product(*(grid[k] for k in keys)):
            values = dict(zip(keys, combo, strict=True))
            overrides = (
                [f"{k}={_value(v)}" for k, v in values.items()] + common + [str(o) for o in group.get("overrides", [])]
            )
            jobs.append(Job(_job_name(group["name"], values), tuple(overrides)))
    names = [j.name for j in jobs]
    doubled = sorted({n for n in names if names.count(n) > 1})
    if doubled:
        raise ValueError(f"{path}: jobs named twice: {doubled}")
    return Study(spec["name"], root / spec["export"], jobs, minutes)


def _hx_run() -> list[str]:
    """hx-run as this interpreter's ``python -m hx.cli``: the jobs import the same hx as the runner
    (a checkout or snapshot on PYTHONPATH), whatever console script an installed venv holds."""
    return [sys.executable, "-m", "hx.cli"]


def code_snapshot(repo: Path, rev: str, where: Path) -> Path:
    """A git worktree of ``repo`` at commit ``rev`` under ``where`` (made once, reused after): the code a
    study's jobs import with ``--code``, so that the checkout can change while they run and each run
    records that commit, clean. :class:`~hx.core.code_version.CodeError` for a name git does not
    resolve, and for a worktree found at another commit or with its code edited."""
    return code_version.worktree(repo, code_version.resolve_commit(repo, rev, "--code"), where)


def _ledger(job: Job, work: Path) -> Path:
    """The seconds each of the job's processes ran under a runner, one line each (``unknown``: a resume
    of a process no runner timed), summed into the export's ``run_s``."""
    return work / f"{job.name}.seconds"


def run_seconds(job: Job, work: Path) -> float | None:
    """The seconds the job's processes ran, over every resume; None where a part went uncounted."""
    ledger = _ledger(job, work)
    lines = ledger.read_text().split() if ledger.is_file() else ["unknown"]
    return None if "unknown" in lines or not lines else sum(float(x) for x in lines)


def _open_ledger(job: Job, work: Path) -> None:
    """Before a job's process starts: a start from scratch empties its ledger (earlier attempts left
    nothing it keeps); a resume of a process that no runner timed marks it ``unknown``."""
    checkpoints = work / job.name / "hx" / "checkpoints"
    if not (checkpoints.is_dir() and any(checkpoints.iterdir())):
        _ledger(job, work).write_text("")
    elif not _ledger(job, work).is_file():
        _ledger(job, work).write_text("unknown\n")


def _start(job: Job, work: Path, code: Path | None = None) -> subprocess.Popen:
    run_dir = work / job.name
    run_dir.mkdir(parents=True, exist_ok=True)
    _open_ledger(job, work)
    command = [*_hx_run(), *job.overrides, f"hydra.run.dir={run_dir}", f"tracking.uri=sqlite:///{work / 'mlflow.db'}"]
    env = code_version.job_env(code)  # with code: the snapshot's hx before any other
    log = open(work / f"{job.name}.log", "a")  # closed with the process
    # its own session: a Ctrl-C at the terminal reaches the job only through the runner, once; its working
    # directory is its output directory, so that the runner's (a checkout) never shadows PYTHONPATH
    proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                            cwd=run_dir)
    (work / f"{job.name}.pid").write_text(str(proc.pid))
    return proc


def _export(study: Study, job: Job, work: Path) -> Path:
    from mlflow.tracking import MlflowClient

    files = work / job.name / "hx"
    run_id = (files / "mlflow_run_id").read_text().strip()
    versions = json.loads((files / "versions.json").read_text()) if (files / "versions.json").is_file() else None
    client = MlflowClient(tracking_uri=f"sqlite:///{work / 'mlflow.db'}")
    path = study.exported(job)
    export_run(client, run_id, path, job=job.name, overrides=list(job.overrides), versions=versions,
               run_s=run_seconds(job, work))
    return path


def _finished_run(job: Job, work: Path) -> bool:
    """Whether the job's MLflow run in the study's store FINISHED (a runner stopped before exporting it)."""
    id_file = work / job.name / "hx" / "mlflow_run_id"
    if not id_file.is_file() or not (work / "mlflow.db").is_file():
        return False
    from mlflow.tracking import MlflowClient

    try:
        run = MlflowClient(tracking_uri=f"sqlite:///{work / 'mlflow.db'}").get_run(id_file.read_text().strip())
    except Exception:  # a run the store does not have: not finished
        return False
    return run.info.status == "FINISHED"


def _running_elsewhere(job: Job, work: Path) -> bool:
    """Whether another runner's process still runs the job (its lock file names a live process)."""
    lock = work / f"{job.name}.pid"
    if not lock.is_file():
        return False
    try:
        os.kill(int(lock.read_text().strip()), 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:
        return True
    return True


#: Signals that stop a runner: each is passed on to the running jobs, which save a checkpoint at their
#: next episode end and exit (a second Ctrl-C stops them at once); SIGHUP is passed on as SIGTERM.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class StudyStopped(Exception):
    """A runner stopped by a signal after its running jobs saved and exited; ``signum`` is the signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _Stops:
    """While installed: a stop signal is recorded and passed on to every running job."""

    def __init__(self, running: dict) -> None:
        self.running = running
        self.received: list[int] = []
        self._previous: dict = {}

    def _on_signal(self, signum, frame) -> None:
        self.received.append(signum)
        forwarded = signal.SIGTERM if signum == signal.SIGHUP else signum
        for proc, _ in self.running.values():
            if proc.poll() is None:
                proc.send_signal(forwarded)

    def __enter__(self) -> _Stops:
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._on_signal) for sig in STOP_SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def _seed(job: Job) -> int:
    """The job's seed (-1 for a job without one: it goes first)."""
    given = [o.split("=", 1)[1] for o in job.overrides if o.startswith("seed=")]
    return int(given[-1]) if given and given[-1].lstrip("-").isdigit() else -1


def _pending(study: Study, work: Path, only: str | None, seeds_first: bool = False) -> list[Job]:
    """The missing jobs to run here, in the study's order (``seeds_first``: every job of seed 0, then of
    seed 1, ...: each group's first seeds soonest); a finished but unexported one is exported, another
    runner's left."""
    pending = []
    for job in study.missing():
        if only is not None and not job.name.startswith(only):
            continue
        if _finished_run(job, work):
            print(f"[study] {job.name} had finished; exported to {_export(study, job, work)}", flush=True)
        elif _running_elsewhere(job, work):
            print(f"[study] {job.name} is running in another process ({work / job.name}.pid); left to it", flush=True)
        else:
            pending.append(job)
    return sorted(pending, key=_seed) if seeds_first else pending  # sorted() is stable: the study's order


def _ended(study: Study, job: Job, proc: subprocess.Popen, began: float, work: Path, count: str,
           stopping: bool) -> str:
    """Report (and export) a job whose process ended: ``finished``, ``stopped`` or ``failed``."""
    minutes = (time.time() - began) / 60
    with _ledger(job, work).open("a") as ledger:
        ledger.write(f"{60 * minutes:.1f}\n")
    if proc.returncode == 0:
        path = _export(study, job, work)
        print(f"[study] {count} {job.name} finished in {minutes:.1f} min; exported to {path}", flush=True)
        return "finished"
    if stopping and proc.returncode in {128 + s for s in STOP_SIGNALS}:
        print(f"[study] {count} {job.name} saved a checkpoint and stopped after {minutes:.1f} min; the next run "
              "of this study resumes it", flush=True)
        return "stopped"
    if stopping and proc.returncode in {-s for s in STOP_SIGNALS}:  # stopped before its run had opened
        print(f"[study] {count} {job.name} stopped after {minutes:.1f} min, before its first checkpoint; the next "
              "run of this study starts it again", flush=True)
        return "stopped"
    print(f"[study] {count} {job.name} FAILED (exit {proc.returncode}) after {minutes:.1f} min; "
          f"its log: {work / job.name}.log, which ends:", flush=True)
    for line in _log_tail(work / f"{job.name}.log"):
        print(f"    {line}", flush=True)
    return "failed"


_PROGRESS = re.compile(r"\d+%\|")  # a tqdm bar: "explore:  42%|####      | 4201/10000 [...]"


def _log_tail(log: Path, lines: int = 6) -> list[str]:
    """The last lines of a job's log, progress bars left out (they rewrite one line with carriage returns)."""
    if not log.is_file():
        return []
    ends = (line.rstrip("\r").rsplit("\r", 1)[-1].rstrip() for line in log.read_text(errors="replace").split("\n"))
    # what a job printed after a bar without a newline follows the bar's closing "]"
    kept = [end.rsplit("]", 1)[-1].strip() if _PROGRESS.search(end) else end for end in ends]
    return [line for line in kept if line][-lines:]


#: A progress bar's last state in a job's log: ``explore:  82%|...| 8206/10000 [09:54<02:51, ...``.
PROGRESS = re.compile(r"(\w[\w ]*?):\s+\d+%\|[^|\r\n]*\|\s*(\d+)/(\d+)\b")


def progress(log: Path) -> tuple[str, int, int] | None:
    """The last progress bar in the job's log: (its label, steps done, steps in all); None without one."""
    if not log.is_file():
        return None
    with log.open("rb") as f:
        f.seek(max(0, log.stat().st_size - 4096))
        tail = f.read().decode("utf-8", errors="replace")
    found = PROGRESS.findall(tail)
    if not found:
        return None
    label, done, total = found[-1]
    return label.strip(), int(done), int(total)


def job_state(job: Job, work: Path) -> str:
    """Where a job that is not exported stands on this machine: ``running`` (a live process holds it;
    with its progress bar's count where its log has one), ``finished`` (its run finished, not yet
    exported), ``stopped at step N`` (the next run resumes it from that checkpoint), ``started`` (its
    run opened, no checkpoint yet: the next run starts it over), ``failed to start (WHEN: LAST LINE), ...``
    (a log, no run: when the log was last written and its last line, so that an old failure reads as
    old) or ``missing``."""
    if _running_elsewhere(job, work):
        bar = progress(work / f"{job.name}.log")
        return f"running ({bar[0]} {bar[1]}/{bar[2]} steps)" if bar else "running"
    if _finished_run(job, work):
        return "finished"
    from hx.core.checkpoint import FILE, Checkpoints  # torch: only here, not at the runner's start

    saved = Checkpoints(work / job.name / "hx" / "checkpoints", every=0).files()  # oldest first
    if saved and (newest := FILE.match(saved[-1].name)):
        return f"stopped at step {newest.group(1)}"
    if (work / job.name / "hx" / "mlflow_run_id").is_file():
        return "started"
    if (log := work / f"{job.name}.log").is_file():
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(log.stat().st_mtime))
        last = (_log_tail(log, lines=1) or ["(an empty log)"])[0]
        last = last if len(last) <= 100 else last[:97] + "..."
        return f"failed to start ({when}: {last}); the next run starts it again"
    return "missing"


def _setting(job: Job) -> tuple[str, tuple[str, ...]]:
    """A job's group and its overrides but the seed: jobs alike in cost."""
    return job.name.split("/")[0], tuple(o for o in job.overrides if not o.startswith("seed="))


def time_left(study: Study, jobs: int = 2, work: Path | None = None) -> str:
    """How long the study's missing jobs will take, ``jobs`` at a time: each job costs the median time
    (``run_s``, else ``wall_s``) of exported jobs with the same group and overrides but the seed (or,
    without one, of the same group), else its group's ``minutes`` from the study file; jobs with
    neither are counted, not guessed. With ``work``, a job running there counts for the share of its
    last progress bar still to go."""
    walls: dict[tuple, list[float]] = {}
    for job in study.jobs:
        path = study.exported(job)
        if path.is_file() and (cost := read_export(path).seconds) is not None:
            walls.setdefault(_setting(job), []).append(cost)
            walls.setdefault(_setting(job)[:1], []).append(cost)
    seconds, guessed, unknown = 0.0, set[str](), dict[str, int]()
    for job in study.missing():
        group = _setting(job)[0]
        known = walls.get(_setting(job)) or walls.get((group,))
        bar = progress(work / f"{job.name}.log") if work is not None and _running_elsewhere(job, work) else None
        share = 1 - bar[1] / bar[2] if bar and bar[2] else 1.0
        if known:
            seconds += share * sorted(known)[len(known) // 2]
        elif group in study.minutes:
            seconds += share * 60 * study.minutes[group]
            guessed.add(group)
        else:
            unknown[group] = unknown.get(group, 0) + 1
    if not study.missing():
        return "nothing left to run"
    words = [f"about {seconds / jobs / 3600:.1f} h of running left, {jobs} at a time, from the times of "
             "exported jobs alike (upper bounds where the machine was shared)"]
    if guessed:
        words.append("for " + ", ".join(f"{g} ({study.minutes[g]:g} min a job)" for g in sorted(guessed))
                     + " the study file's guess, until one of its jobs is exported")
    if unknown:
        words.append("not counted: " + ", ".join(f"{n} jobs of {g} (none exported, no minutes given)"
                                                 for g, n in unknown.items()))
    return "; ".join(words)


def run_study(study: Study, work: Path, jobs: int = 2, only: str | None = None, code: Path | None = None,
              seeds_first: bool = False, check_code: Callable[[], object] | None = None) -> int:
    """Run the study's missing jobs ``jobs`` at a time, exporting each as it finishes; the number failed.

    A job whose run already FINISHED in the study's store (a runner stopped before exporting it) is
    exported without running again; a job another runner's live process holds is left to it. SIGINT,
    SIGTERM or SIGHUP stop the runner: no new job starts, the running ones are told to save and stop,
    those that finish meanwhile are exported, and :class:`StudyStopped` is raised once all have exited.
    With ``code`` (a source tree, :func:`code_snapshot`) the jobs import hx from there. ``check_code`` is
    called once before the first job starts (none when nothing is left to start) and may refuse the
    code by raising :class:`~hx.core.code_version.CodeError`."""
    pending = _pending(study, work, only, seeds_first)
    if pending and check_code is not None:
        check_code()
    total = len(pending)
    outcomes: list[str] = []
    print(f"[study] {study.name}: {len(study.jobs) - len(study.missing())} of {len(study.jobs)} jobs exported "
          f"in {study.export}; running {total}{f' matching {only!r}' if only else ''}, {jobs} at a time, in {work}",
          flush=True)
    running: dict[Job, tuple[subprocess.Popen, float]] = {}
    with _Stops(running) as stops:
        while (pending and not stops.received) or running:
            while pending and len(running) < jobs and not stops.received:
                job = pending.pop(0)
                running[job] = (_start(job, work, code), time.time())
                print(f"[study] started {job.name}: hx-run {' '.join(job.overrides)}", flush=True)
            time.sleep(0.5 if stops.received else 5)
            for job, (proc, began) in list(running.items()):
                if proc.poll() is None:
                    continue
                del running[job]
                outcomes.append(_ended(study, job, proc, began, work, f"{len(outcomes) + 1}/{total}",
                                       bool(stops.received)))
    failed = outcomes.count("failed")
    if stops.received:
        name = signal.Signals(stops.received[0]).name
        left = total - outcomes.count("finished") - failed
        stopped = outcomes.count("stopped")
        print(f"[study] {study.name}: stopped by {name}; {left} of {total} jobs not finished ({stopped} stopped, "
              f"{failed} failed; their directories are in {work}); run the same command again to resume them",
              flush=True)
        raise StudyStopped(stops.received[0])
    print(
        f"[study] {study.name}: {total - failed} of {total} jobs finished, {failed} failed; exports in {study.export}",
        flush=True,
    )
    return failed


def group_commands(path: Path, scale: str | None = None, launcher: str | None = None) -> list[str]:
    """One ``hx-run -m`` per group of the study file (a Hydra sweep over its grid), for a cluster:
    ``scale`` replaces the study's ``scale=`` override, ``launcher`` adds ``hydra/launcher=...``."""
    spec = yaml.safe_load(Path(path).read_text())
    common = [str(o) for o in spec.get("common", [])]
    if scale is not None:
        common = [o for o in common if not o.startswith("scale=")] + [f"scale={scale}"]
    commands = []
    for group in spec["groups"]:
        grid = " ".join(f"{k}={','.join(_value(v) for v in values)}" for k, values in (group.get("grid") or {}).items())
        words = ["hx-run -m", *(f"hydra/launcher={launcher}",) * (launcher is not None), grid, *common,
                 *[str(o) for o in group.get("overrides", [])], f"++experiment.sweep={spec['name']}_{group['name']}"]
        commands.append(" ".join(w for w in words if w))
    return commands


def export_from_store(study: Study, uri: str, experiment: str = "hx") -> list[Path]:
    """Export the study's missing jobs from runs of a store (a cluster's sweeps): a FINISHED run is a
    job's when it carries every one of the job's overrides; the newest such run is taken."""
    from mlflow.tracking import MlflowClient

    from hx.analysis.store import find_runs

    client = MlflowClient(tracking_uri=uri)
    runs = list(reversed(find_runs(client, experiment, status="FINISHED")))  # newest first
    written = []
    for job in study.missing():
        for run in runs:
            if set(job.overrides) <= set(run.data.tags.get("overrides", "").split()):
                export_run(client, run.info.run_id, study.exported(job), job=job.name, overrides=list(job.overrides))
                written.append(study.exported(job))
                break
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hx.analysis.study", description=__doc__.split("\n")[0])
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
        missing = set(study.missing())
        width = max(len(job.name) for job in study.jobs)
        for job in study.jobs:
            print(f"{job.name:<{width}}  {job_state(job, work) if job in missing else 'exported'}")
        print(f"{len(study.jobs) - len(missing)} of {len(study.jobs)} exported in {study.export}; "
              f"the others' directories are looked for in {work}")
        print(time_left(study, args.jobs, work))
        return 0
    if args.command == "reexport":
        done = [
            j for j in study.jobs if study.exported(j).is_file() and (work / j.name / "hx" / "mlflow_run_id").is_file()
        ]
        for job in done:
            _export(study, job, work)
        print(f"[study] re-exported {len(done)} jobs from {work}")
        return 0
    work.mkdir(parents=True, exist_ok=True)
    return _run(parser, args, study, work)


def _run(parser: argparse.ArgumentParser, args: argparse.Namespace, study: Study, work: Path) -> int:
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


if __name__ == "__main__":
    sys.exit(main())
