"""Failure isolation in sweeps: a job that raises is recorded and the sweep goes on; at its end the
sweep prints the failed jobs with their overrides and exits non-zero.

Failures are appended, one JSON line each, to ``<sweep dir>/failed_jobs.jsonl``, a file every job can
reach wherever it runs (in-process, joblib workers, Slurm nodes sharing the file system).
"""
from __future__ import annotations

import json
import os
import traceback
from pathlib import Path

from hx.core.console import get as _get_log

log = _get_log(__name__)

FAILURES_FILE = "failed_jobs.jsonl"


def record_failure(sweep_dir: str | os.PathLike, job: int | str, overrides: list[str], err: BaseException) -> None:
    """Append one failed job (its number, overrides, exception) to the sweep's failure file."""
    entry = {"job": job, "overrides": list(overrides), "error": f"{type(err).__name__}: {err}"}
    with open(Path(sweep_dir) / FAILURES_FILE, "a") as handle:  # one short line: appends stay whole
        handle.write(json.dumps(entry) + "\n")


def read_failures(sweep_dir: str | os.PathLike) -> list[dict]:
    path = Path(sweep_dir) / FAILURES_FILE
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def summary(failures: list[dict]) -> str:
    """The end-of-sweep report of the failed jobs."""
    lines = [f"[hx] {len(failures)} job(s) of the sweep failed:"]
    for f in sorted(failures, key=lambda f: str(f["job"])):
        lines.append(f"  #{f['job']}: {' '.join(f['overrides'])}\n      {f['error'].splitlines()[0][:300]}")
    return "\n".join(lines)


def report_job_failure(job: int | str, err: BaseException) -> None:
    """Print a failed job's traceback (a bad config: its message) to stderr; the sweep goes on."""
    from hx.core.config import ConfigError

    if isinstance(err, ConfigError):
        log.error(f"hx-run: invalid configuration\n{err}")
    else:
        log.error("".join(traceback.format_exception(err)).rstrip())
    log.error(f"[hx] job #{job} failed ({type(err).__name__}); the sweep goes on")
