"""The study runner: a study's missing jobs, so many at a time, each exported as it finishes; a signal
stops it with every running job checkpointed, and the same command resumes them."""
from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

from hx.study.exporting import export_job
from hx.study.ledger import add_seconds
from hx.study.processes import STOP_SIGNALS, Stops, StudyStopped, start
from hx.study.state import finished_run, log_tail, running_elsewhere
from hx.study.study_file import JobSpec, Study


def _seed(job: JobSpec) -> int:
    """The job's seed (-1 for a job without one: it goes first)."""
    given = [o.split("=", 1)[1] for o in job.overrides if o.startswith("seed=")]
    return int(given[-1]) if given and given[-1].lstrip("-").isdigit() else -1


def pending(study: Study, work: Path, only: str | None, seeds_first: bool = False) -> list[JobSpec]:
    """The missing jobs to run here, in the study's order (``seeds_first``: every job of seed 0, then of
    seed 1, ...: each group's first seeds soonest); a finished but unexported one is exported, another
    runner's left."""
    found = []
    for job in study.missing():
        if only is not None and not job.name.startswith(only):
            continue
        if finished_run(job, work):
            print(f"[study] {job.name} had finished; exported to {export_job(study, job, work)}", flush=True)
        elif running_elsewhere(job, work):
            print(f"[study] {job.name} is running in another process ({work / job.name}.pid); left to it", flush=True)
        else:
            found.append(job)
    return sorted(found, key=_seed) if seeds_first else found  # sorted() is stable: the study's order


def ended(study: Study, job: JobSpec, proc: subprocess.Popen, began: float, work: Path, count: str,
          stopping: bool) -> str:
    """Report (and export) a job whose process ended: ``finished``, ``stopped`` or ``failed``."""
    minutes = (time.time() - began) / 60
    add_seconds(job, work, 60 * minutes)
    if proc.returncode == 0:
        path = export_job(study, job, work)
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
    for line in log_tail(work / f"{job.name}.log"):
        print(f"    {line}", flush=True)
    return "failed"


def _wait_for_an_exit(running: dict[JobSpec, tuple[subprocess.Popen, float]], seconds: float,
                      stops: Stops) -> None:
    """Sleep until a running job has exited, a stop signal has come (newly) or ``seconds`` have passed."""
    deadline, signals = time.monotonic() + seconds, len(stops.received)
    while (time.monotonic() < deadline and len(stops.received) == signals
           and all(proc.poll() is None for proc, _ in running.values())):
        time.sleep(0.1)


def run_study(study: Study, work: Path, jobs: int = 2, only: str | None = None, code: Path | None = None,
              seeds_first: bool = False, check_code: Callable[[], object] | None = None) -> int:
    """Run the study's missing jobs ``jobs`` at a time, exporting each as it finishes; the number failed.

    A job whose run already FINISHED in the study's store (a runner stopped before exporting it) is
    exported without running again; a job another runner's live process holds is left to it. SIGINT,
    SIGTERM or SIGHUP stop the runner: no new job starts, the running ones are told to save and stop,
    those that finish meanwhile are exported, and :class:`StudyStopped` is raised once all have exited.
    With ``code`` (a source tree, :func:`hx.study.snapshot.code_snapshot`) the jobs import hx from there.
    ``check_code`` is called once before the first job starts (none when nothing is left to start) and
    may refuse the code by raising :class:`~hx.core.code_version.CodeError`."""
    todo = pending(study, work, only, seeds_first)
    if todo and check_code is not None:
        check_code()
    total = len(todo)
    outcomes: list[str] = []
    print(f"[study] {study.name}: {len(study.jobs) - len(study.missing())} of {len(study.jobs)} jobs exported "
          f"in {study.export}; running {total}{f' matching {only!r}' if only else ''}, {jobs} at a time, in {work}",
          flush=True)
    running: dict[JobSpec, tuple[subprocess.Popen, float]] = {}
    with Stops(running) as stops:
        while (todo and not stops.received) or running:
            while todo and len(running) < jobs and not stops.received:
                job = todo.pop(0)
                running[job] = (start(job, work, code), time.time())
                print(f"[study] started {job.name}: hx-run {' '.join(job.overrides)}", flush=True)
            _wait_for_an_exit(running, 0.5 if stops.received else 5, stops)
            for job, (proc, began) in list(running.items()):
                if proc.poll() is None:
                    continue
                del running[job]
                outcomes.append(ended(study, job, proc, began, work, f"{len(outcomes) + 1}/{total}",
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
