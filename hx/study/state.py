"""Where a study job stands on this machine, read from its files in the work directory: a live
process holding it, its MLflow run, its checkpoints, its log (and the log's last progress bar)."""
from __future__ import annotations

import os
import re
import time
from pathlib import Path

from hx.study.study_file import JobSpec


def store_uri(work: Path) -> str:
    """The MLflow store of a study's jobs on this machine."""
    return f"sqlite:///{work / 'mlflow.db'}"


def finished_run(job: JobSpec, work: Path) -> bool:
    """Whether the job's MLflow run in the study's store FINISHED (a runner stopped before exporting it)."""
    id_file = work / job.name / "hx" / "mlflow_run_id"
    if not id_file.is_file() or not (work / "mlflow.db").is_file():
        return False
    from mlflow.tracking import MlflowClient

    try:
        run = MlflowClient(tracking_uri=store_uri(work)).get_run(id_file.read_text().strip())
    except Exception:  # a run the store does not have: not finished
        return False
    return run.info.status == "FINISHED"


def running_elsewhere(job: JobSpec, work: Path) -> bool:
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


_BAR = re.compile(r"\d+%\|")  # a tqdm bar: "explore:  42%|####      | 4201/10000 [...]"


def log_tail(log: Path, lines: int = 6) -> list[str]:
    """The last lines of a job's log, progress bars left out (they rewrite one line with carriage returns)."""
    if not log.is_file():
        return []
    ends = (line.rstrip("\r").rsplit("\r", 1)[-1].rstrip() for line in log.read_text(errors="replace").split("\n"))
    # what a job printed after a bar without a newline follows the bar's closing "]"
    kept = [end.rsplit("]", 1)[-1].strip() if _BAR.search(end) else end for end in ends]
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


def job_state(job: JobSpec, work: Path) -> str:
    """Where a job that is not exported stands on this machine: ``running`` (a live process holds it;
    with its progress bar's count where its log has one), ``finished`` (its run finished, not yet
    exported), ``stopped at step N`` (the next run resumes it from that checkpoint), ``started`` (its
    run opened, no checkpoint yet: the next run starts it over), ``failed to start (WHEN: LAST LINE), ...``
    (a log, no run: when the log was last written and its last line, so that an old failure reads as
    old) or ``missing``."""
    if running_elsewhere(job, work):
        bar = progress(work / f"{job.name}.log")
        return f"running ({bar[0]} {bar[1]}/{bar[2]} steps)" if bar else "running"
    if finished_run(job, work):
        return "finished"
    from hx.core.checkpoint import FILE, Checkpoints  # torch: only here, not at the runner's start

    saved = Checkpoints(work / job.name / "hx" / "checkpoints", every=0).files()  # oldest first
    if saved and (newest := FILE.match(saved[-1].name)):
        return f"stopped at step {newest.group(1)}"
    if (work / job.name / "hx" / "mlflow_run_id").is_file():
        return "started"
    if (log := work / f"{job.name}.log").is_file():
        when = time.strftime("%Y-%m-%d %H:%M", time.localtime(log.stat().st_mtime))
        last = (log_tail(log, lines=1) or ["(an empty log)"])[0]
        last = last if len(last) <= 100 else last[:97] + "..."
        return f"failed to start ({when}: {last}); the next run starts it again"
    return "missing"
