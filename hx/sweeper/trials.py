"""One trial of a search: its MLflow run and directory, its jobs, its result told to Optuna.

A trial's run nests under the sweep's parent run; its directory ``<sweep dir>/<search>/trial-<n>``
holds that run's id, and its jobs get ``hydra.sweep.dir=<that directory>``, so that each job's run
nests under the trial's (hx.store.tracking reads a job's parent from its sweep directory).
"""
from __future__ import annotations

import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hx.run import sweep_parent
from hx.store import tracking
from hx.tune.plan import Plan, SearchSpec, metric_name, path_value
from hx.tune.score import objective
from hx.tune.space import Bound, format_value


@dataclass
class Search:
    """One search of this sweep: what it searches, where its trials live, what it has seen."""

    spec: SearchSpec
    name: str
    bounds: list[Bound]  # the searched keys that matter for at least one of its jobs
    present: dict[str, list[Bound]]  # per job label: the searched keys that job's config has
    optuna: Any = None  # Optuna's study
    failed: int = 0  # failed trials in this sweep
    references: dict[str, float] = field(default_factory=dict)

    @property
    def slug(self) -> str:
        return re.sub(r"[^\w.\-]", "_", self.name)

    def jobs(self, plan: Plan, values: dict[str, float], directory: Path | None) -> list[list[str]]:
        """The overrides of a trial's jobs: one per combination of the swept envs (and seeds)."""
        where = [] if directory is None else [f"hydra.sweep.dir={path_value(str(directory))}"]
        return [[*plan.fixed, *self.spec.overrides, *combo.overrides,
                 *(f"{b.key}={format_value(values[b.key])}" for b in self.bounds if b in self.present[combo.label]),
                 *where] for combo in plan.combos]


@dataclass
class Pending:
    """A trial in flight: its Optuna trial, sampled values, MLflow run, directory and jobs."""

    search: Search
    trial: Any
    values: dict[str, float]
    run: tracking.Run
    directory: Path
    jobs: list[list[str]]

    def shown(self) -> str:
        return ", ".join(f"{k}={format_value(v)}" for k, v in self.values.items())


def job_value(result) -> float | None:
    """A finished job's objective (its return value), None when it failed or returned none."""
    from hydra.core.utils import JobStatus

    if result.status != JobStatus.COMPLETED:
        return None
    value = result.return_value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def child_dir(directory: Path, parent_run_id: str | None) -> Path:
    """A directory whose jobs nest under ``parent_run_id`` (hx.store.tracking reads the id file there)."""
    directory.mkdir(parents=True, exist_ok=True)
    if parent_run_id:
        (directory / sweep_parent.PARENT_ID_FILE).write_text(parent_run_id)
    return directory


@dataclass
class Trials:
    """Starts and finishes the trials of one sweep (its store, experiment, directory, parent run)."""

    uri: str
    experiment: str
    artifact_location: str | None
    storage_url: str
    sweep_dir: Path
    parent_run_id: str | None
    normalize: str
    heartbeats: Any

    def start(self, search: Search, plan: Plan) -> Pending:
        trial = search.optuna.ask()
        self.heartbeats.add(trial)
        values = {b.key: b.suggest(trial) for b in search.bounds}
        tags = {"hx.search": search.name, "hx.trial": str(trial.number), "hx.search_storage": self.storage_url,
                "overrides": " ".join([*plan.fixed, *search.spec.overrides]),
                **{f"hx.search.{k}": v for k, v in search.spec.labels.items()}}
        run = tracking.Run(self.uri, self.experiment, run_name=f"{search.name} trial {trial.number}", tags=tags,
                           parent_run_id=self.parent_run_id, artifact_location=self.artifact_location)
        run.log_params({k: format_value(v) for k, v in values.items()})
        directory = child_dir(self.sweep_dir / search.slug / f"trial-{trial.number}", run.run_id)
        trial.set_user_attr("hx.mlflow_run_id", run.run_id)
        trial.set_user_attr("hx.dir", str(directory))
        return Pending(search, trial, values, run, directory, search.jobs(plan, values, directory))

    def finish(self, pending: Pending, plan: Plan, results) -> None:
        """Tell Optuna the trial's objective (FAIL if a job failed); log it on the trial's run."""
        from optuna.trial import TrialState

        search, trial, run = pending.search, pending.trial, pending.run
        self.heartbeats.discard(trial)
        values = {c.label: job_value(r) for c, r in zip(plan.combos, results, strict=True)}
        failed = [label for label, v in values.items() if v is None]
        if failed:
            trial.set_user_attr("hx.failed_jobs", failed)
            search.optuna.tell(trial, state=TrialState.FAIL)
            run.set_tag("hx.failed_jobs", ", ".join(failed))
            run.end("FAILED")
            search.failed += 1
            self.forward_failures(pending)
            print(f"[hx-tune] {search.name} trial {trial.number} ({pending.shown()}) FAILED: job(s) "
                  f"{', '.join(failed)} (see {pending.directory})", file=sys.stderr)
            return
        finished = {label: v for label, v in values.items() if v is not None}  # all of them, by now
        value, scores = objective(finished, search.references, self.normalize)
        metrics = {"objective": value}
        for label in finished:
            name = metric_name(label)
            metrics[f"score/{name}"], metrics[f"value/{name}"] = scores[label], finished[label]
            if label in search.references:
                metrics[f"reference/{name}"] = search.references[label]
        run.log_metrics(metrics, step=0)
        trial.set_user_attr("hx.values", values)
        search.optuna.tell(trial, value)
        run.end("FINISHED")
        print(f"[hx-tune] {search.name} trial {trial.number}: objective {value:.4g} at {pending.shown()}")

    def interrupted(self, batch: list[Pending]) -> None:
        """The sweep stops with trials in flight: each runs again, with the same values, next time."""
        from hx.tune.storage import retry

        for pending in batch:
            self.heartbeats.discard(pending.trial)
            retry(pending.search.optuna, pending.trial)
            pending.run.end("KILLED")

    def forward_failures(self, pending: Pending) -> None:
        """Copy a trial's failed-job records into the sweep's, so the sweep ends FAILED and lists them."""
        from hx.run.failures import FAILURES_FILE

        source = pending.directory / FAILURES_FILE
        if not source.is_file():
            return
        with open(self.sweep_dir / FAILURES_FILE, "a") as out:
            for line in source.read_text().splitlines():
                if line.strip():
                    entry = json.loads(line)
                    entry["job"] = f"{pending.search.slug}/trial-{pending.trial.number}/{entry['job']}"
                    out.write(json.dumps(entry) + "\n")
