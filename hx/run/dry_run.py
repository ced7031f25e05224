"""``dry_run=true``: list a sweep's jobs, their env steps and where they would log; run nothing."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from hx.core.console import get as get_log
from hx.run.job import Job
from hx.store import tracking

log = get_log(__name__)

JOBS_FILE = "dry_run_jobs.jsonl"


def env_steps(cfg: DictConfig) -> int:
    """The real env steps a job would take, as its experiment declares them (the chain: an upper
    bound, every episode to its end)."""
    from hydra.utils import get_class

    experiment: Any = get_class(cfg.experiment._target_)  # an hx.experiments.base.Experiment, loaded at run time
    return experiment.env_steps(cfg)


def describe_job(cfg: DictConfig, current: Job) -> dict:
    """Print one job's line and append it to the sweep's dry-run file."""
    job = {
        "job": current.number,
        "overrides": list(current.overrides),
        "env_steps": env_steps(cfg),
        "uri": tracking.resolve_uri(cfg.tracking.uri, current.launch_dir),
        "experiment": cfg.tracking.experiment,
    }
    log.info(f"[hx] dry run #{job['job']}: {' '.join(job['overrides'])} | {job['env_steps']} env steps | "
             f"would log to {job['uri']} (experiment {job['experiment']})")
    if current.sweep_dir is not None:
        with open(current.sweep_dir / JOBS_FILE, "a") as handle:
            handle.write(json.dumps(job) + "\n")
    return job


def start(sweep_dir: str | os.PathLike) -> None:
    """Forget the jobs listed by an earlier dry run into the same sweep directory."""
    (Path(sweep_dir) / JOBS_FILE).unlink(missing_ok=True)


def summarize(sweep_dir: str | os.PathLike) -> list[dict]:
    """Print the sweep's job count and total env steps; returns the jobs."""
    path = Path(sweep_dir) / JOBS_FILE
    jobs = [json.loads(line) for line in path.read_text().splitlines()] if path.is_file() else []
    total = sum(j["env_steps"] for j in jobs)
    print(f"[hx] dry run: {len(jobs)} jobs, {total} env steps in all; nothing was run or logged")
    return jobs
