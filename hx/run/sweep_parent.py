"""A sweep's MLflow parent run: the Hydra callback that opens it, and how jobs find it.

Every job of a multirun nests under one parent run, whose id is written to
``<sweep dir>/mlflow_parent_run_id``; jobs read it wherever they run (in-process, joblib workers,
Slurm nodes sharing the file system, Ray actors). Rerunning a sweep with its ``hydra.sweep.dir``
reopens that parent (its unfinished jobs resume, its finished ones are reported); a finished sweep
rerun with the same overrides launches nothing. ``rerun=true`` starts a new parent. A sweep ends
with its summary: the table ``hx-report`` prints for it, on the console and logged on the parent run.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, read_write

from hx.store.tracking import RETRY_TIMEOUT_S, Run, artifact_root, resolve_uri, run_status, set_retry_timeout, ui_hint

PARENT_ID_FILE = "mlflow_parent_run_id"


class SweepParentRun(Callback):
    """Hydra callback: a multirun gets one MLflow parent run; every job of it nests under it.

    The parent's id is written to ``<sweep dir>/mlflow_parent_run_id``, which jobs read wherever
    they run (in-process, joblib workers, Slurm nodes sharing the file system).
    """

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        """In the job's own process (joblib worker, Slurm node, Ray actor): its retry timeout."""
        set_retry_timeout(config.tracking.get("retry_timeout_s", RETRY_TIMEOUT_S))

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        set_retry_timeout(config.tracking.get("retry_timeout_s", RETRY_TIMEOUT_S))
        sweep_dir = Path(config.hydra.sweep.dir)
        sweep_dir.mkdir(parents=True, exist_ok=True)
        # Pin the directory: a job requeued hours later by submitit must find its checkpoints in
        # the same place, not in a new ${now:...}.
        with read_write(config.hydra.sweep):
            config.hydra.sweep.dir = str(sweep_dir)
        if config.get("dry_run"):
            from hx.run.dry_run import start

            start(sweep_dir)
            return  # nothing is logged
        uri = resolve_uri(config.tracking.uri, config.hydra.runtime.cwd)
        overrides = list(config.hydra.overrides.task)
        name = config.experiment.get("sweep") or "sweep"  # experiment=chain|table1|table2 name theirs
        previous = parent_run_id(sweep_dir)
        status = run_status(uri, previous) if previous and not config.get("rerun") else None
        if previous is not None and status is not None:
            self._reopen(uri, config, previous, status, overrides)
            return
        run = Run(
            uri,
            config.tracking.experiment,
            run_name=f"{name} {sweep_dir.name}",
            tags={"hx.sweep": "true", "hx.sweep_name": name, "hx.sweep_dir": str(sweep_dir.resolve()),
                  "overrides": " ".join(overrides)},
            artifact_location=artifact_root(uri, config.tracking.artifact_root),
        )
        (sweep_dir / PARENT_ID_FILE).write_text(run.run_id)
        self._run = run
        print(f"[hx] sweep parent run {run.run_id} in {uri}")

    def _reopen(self, uri: str, config: DictConfig, parent: str, status: str, overrides: list[str]) -> None:
        """The sweep ran in this directory before: a finished one with the same overrides is
        reported and nothing is launched; otherwise its parent is reopened for the jobs."""
        from mlflow.tracking import MlflowClient

        from hx.store.tracking import retry_locked

        client = MlflowClient(tracking_uri=uri)
        before = retry_locked(client.get_run, parent)
        experiment_id = before.info.experiment_id
        if status == "FINISHED" and before.data.tags.get("overrides") == " ".join(overrides):
            children = retry_locked(client.search_runs, [experiment_id],
                                    f"tags.mlflow.parentRunId = '{parent}'")
            done = sum(r.info.status == "FINISHED" for r in children)
            print_summary(uri, parent, config, log=False)  # logged on the parent when the sweep ended
            print(f"[hx] this sweep finished already: parent run {parent} in {uri}, {done} of {len(children)} "
                  f"runs FINISHED; nothing was run (rerun=true starts new runs)\n"
                  f"[hx] runs table: {ui_hint(uri, experiment_id)}")
            raise SystemExit(0)
        self._run = Run(uri, config.tracking.experiment, run_name=before.info.run_name, tags={},
                        resume_run_id=parent)
        self._run.set_tag("overrides", " ".join(overrides))  # what it swept last: a rerun of it launches nothing
        print(f"[hx] sweep parent run {parent} in {uri} (reopened: finished jobs are reported, the others resume)")

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        from hx.run.failures import read_failures, summary

        if config.get("dry_run"):
            from hx.run.dry_run import JOBS_FILE, summarize
            from hx.run.job import remove_unused

            summarize(config.hydra.sweep.dir)
            remove_unused(config.hydra.sweep.dir, config.hydra.runtime.cwd, also=(JOBS_FILE,))  # a dry run makes none
        failures = read_failures(config.hydra.sweep.dir)
        run = getattr(self, "_run", None)
        if run is not None:
            if failures:
                run.set_tag("hx.failed_jobs", ", ".join(f"#{f['job']}" for f in failures))
            print_summary(run.uri, run.run_id, config)
            run.end("FAILED" if failures else "FINISHED")
            print(f"[hx] sweep finished; runs table: {ui_hint(run.uri, run.experiment_id)}\n"
                  f"[hx] jobs' output directories: {config.hydra.sweep.dir}/<job number>; rerun the same "
                  f"command with hydra.sweep.dir={config.hydra.sweep.dir} to resume unfinished jobs")
        if failures:
            print(summary(failures), file=sys.stderr)
            raise SystemExit(1)


def print_summary(uri: str, parent: str, config: DictConfig, log: bool = True) -> None:
    """Print the sweep's summary, the table ``hx-report`` would print for it (hx.analysis.report.sweep_summary),
    written under ``<sweep dir>/report/`` and, with ``log``, logged on the parent run (``report/<name>``).
    A summary that cannot be made is one line; the sweep's outcome does not depend on it."""
    from hx.analysis.report import sweep_summary

    try:
        name = sweep_summary(uri, parent, config.experiment.get("sweep"), Path(config.hydra.sweep.dir) / "report",
                             config.tracking.experiment, log=log)
    except Exception as err:  # a summary never fails the sweep
        print(f"[hx] no sweep summary: {type(err).__name__}: {err}", file=sys.stderr)
        return
    if name is None:
        print("[hx] no sweep summary: no hx-report table reads this sweep's runs (none finished?)")
    else:
        print(f"[hx] the sweep's summary above is `hx-report {name} --parent {parent} --uri {uri}`")


def parent_run_id(sweep_dir: str | os.PathLike | None) -> str | None:
    if sweep_dir is None:
        return None
    path = Path(sweep_dir) / PARENT_ID_FILE
    return path.read_text().strip() if path.is_file() else None
