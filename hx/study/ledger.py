"""The seconds a study job's processes ran, over every resume: one line per process in
``<work>/<job>.seconds`` (``unknown``: a resume of a process no runner timed), summed into the
export's ``run_s``."""
from __future__ import annotations

from pathlib import Path

from hx.study.study_file import JobSpec


def ledger(job: JobSpec, work: Path) -> Path:
    """The job's ledger file in the work directory."""
    return work / f"{job.name}.seconds"


def run_seconds(job: JobSpec, work: Path) -> float | None:
    """The seconds the job's processes ran, over every resume; None where a part went uncounted."""
    path = ledger(job, work)
    lines = path.read_text().split() if path.is_file() else ["unknown"]
    return None if "unknown" in lines or not lines else sum(float(x) for x in lines)


def open_ledger(job: JobSpec, work: Path) -> None:
    """Before a job's process starts: a start from scratch empties its ledger (earlier attempts left
    nothing it keeps); a resume of a process that no runner timed marks it ``unknown``."""
    checkpoints = work / job.name / "hx" / "checkpoints"
    if not (checkpoints.is_dir() and any(checkpoints.iterdir())):
        ledger(job, work).write_text("")
    elif not ledger(job, work).is_file():
        ledger(job, work).write_text("unknown\n")


def add_seconds(job: JobSpec, work: Path, seconds: float) -> None:
    """Count one ended process of the job."""
    with ledger(job, work).open("a") as out:
        out.write(f"{seconds:.1f}\n")
