"""A sweep's MLflow parent run: the Hydra callback that opens it, and how jobs find it.

Every job of a multirun nests under one parent run, whose id is written to
``<sweep dir>/mlflow_parent_run_id``; jobs read it wherever they run (in-process, joblib workers,
Slurm nodes sharing the file system, Ray actors). Rerunning a sweep with its ``hydra.sweep.dir``
reopens that parent (its unfinished jobs resume, its finished ones are reported); a finished sweep
rerun with the same overrides launches nothing. ``rerun=true`` starts a new parent. The parent says
what the sweep compares (:mod:`hx.run.sweep_spec`: a name from its overrides, a param per override,
tag ``hx.group_by``). A sweep ends with each group's mean curve over its seeds logged on the parent
(:mod:`hx.run.sweep_curves`) and its summary: the table ``hx-report`` prints for it, on the console
and logged on the parent run.

A stop signal (Ctrl-C) stops the whole sweep: the running job stops (:mod:`hx.core.checkpoint`), no
further job starts, and :func:`stop` ends the parent KILLED with the command that continues it - the
same command (:mod:`hx.run.sweep_state` finds the stopped sweep's directory from its overrides).
"""
from __future__ import annotations

import os
import shlex
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, read_write

from hx.run import sweep_spec, sweep_state
from hx.run.sweep_state import SweepStopped
from hx.store.tracking import RETRY_TIMEOUT_S, Run, artifact_root, resolve_uri, run_status, set_retry_timeout, ui_hint

PARENT_ID_FILE = "mlflow_parent_run_id"
STOPPED_TAG = "hx.preempted"  # on a stopped parent, as on a stopped job: why, and the command that continues it


_active: dict[str, Any] = {}  # the sweep this process runs: its callback, directory and launch directory


@contextmanager
def _sigint_deferred() -> Iterator[None]:
    """Hold a Ctrl-C while the parent run is made and its id written (a run made but not recorded
    would be left RUNNING beside the one a rerun makes); it interrupts once that is done."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    before = signal.signal(signal.SIGINT, lambda signum, frame: held.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)
    if held:
        raise KeyboardInterrupt


class SweepParentRun(Callback):
    """Hydra callback: a multirun gets one MLflow parent run; every job of it nests under it.

    The parent's id is written to ``<sweep dir>/mlflow_parent_run_id``, which jobs read wherever
    they run (in-process, joblib workers, Slurm nodes sharing the file system).
    """

    _run: Run  # the parent, once made or reopened (unset in a dry run)

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        """In the job's own process (joblib worker, Slurm node, Ray actor): its retry timeout."""
        set_retry_timeout(config.tracking.get("retry_timeout_s", RETRY_TIMEOUT_S))

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        set_retry_timeout(config.tracking.get("retry_timeout_s", RETRY_TIMEOUT_S))
        sweep_dir = Path(config.hydra.sweep.dir)
        _active.update(callback=self, sweep_dir=sweep_dir, launch_dir=config.hydra.runtime.cwd)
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
        spec = sweep_spec.of_config(config)
        name = spec.preset or "sweep"  # hx.sweep_name: the paper presets (chain, table1, ...) name theirs
        previous = parent_run_id(sweep_dir)
        status = run_status(uri, previous) if previous and not config.get("rerun") else None
        if previous is not None and status is not None:
            with _sigint_deferred():
                self._reopen(uri, config, previous, status, overrides)
                _describe(self._run, spec)
                sweep_state.write(sweep_dir, overrides, "RUNNING")
            return
        with _sigint_deferred():
            run = Run(
                uri,
                config.tracking.experiment,
                run_name=spec.name(),
                tags={"hx.sweep": "true", "hx.sweep_name": name, "hx.sweep_dir": str(sweep_dir.resolve()),
                      "overrides": " ".join(overrides)},
                artifact_location=artifact_root(uri, config.tracking.artifact_root),
            )
            _describe(run, spec)
            (sweep_dir / PARENT_ID_FILE).write_text(run.run_id)
            self._run = run
            sweep_state.write(sweep_dir, overrides, "RUNNING")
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
        _active.clear()
        if run is not None:
            if failures:
                run.set_tag("hx.failed_jobs", ", ".join(f"#{f['job']}" for f in failures))
            print_curves(run)
            print_summary(run.uri, run.run_id, config)
            run.end("FAILED" if failures else "FINISHED")
            sweep_state.set_status(config.hydra.sweep.dir, "FAILED" if failures else "FINISHED")
            print(f"[hx] sweep finished; runs table: {ui_hint(run.uri, run.experiment_id)}\n"
                  f"[hx] jobs' output directories: {config.hydra.sweep.dir}/<job number>; rerun the same "
                  f"command with hydra.sweep.dir={config.hydra.sweep.dir} to resume unfinished jobs")
        if failures:
            print(summary(failures), file=sys.stderr)
            raise SystemExit(1)


def _describe(run: Run, spec: sweep_spec.SweepSpec) -> None:
    """Log what the sweep compares on its parent: a param per override (a swept key's values joined
    by ","; a reopened parent gains the params it lacks, MLflow keeps a param's first value) and the
    keys its jobs are compared by (tag hx.group_by). Never fails the sweep."""
    try:
        have = run.client.get_run(run.run_id).data.params
        run.log_params({k: v for k, v in spec.params().items() if k not in have})
        if spec.group_keys():
            run.set_tag(sweep_spec.GROUP_TAG, " ".join(spec.group_keys()))
    except Exception as err:  # the comparison's description is a convenience; the jobs are the sweep
        print(f"[hx] the sweep's params were not logged: {type(err).__name__}: {err}", file=sys.stderr)


def print_curves(run: Run) -> None:
    """Log each group's mean curve on the parent run (hx.run.sweep_curves) and say which; a curve that
    cannot be made is one line, and the sweep's outcome does not depend on it."""
    from hx.run import sweep_curves
    from hx.store.tracking import retry_locked

    try:
        experiment = retry_locked(run.client.get_experiment, run.experiment_id).name
        curves = sweep_curves.log_on_parent(run.client, run.run_id, experiment)
    except Exception as err:  # the curves never fail the sweep
        print(f"[hx] no per-group curves on the parent run: {type(err).__name__}: {err}", file=sys.stderr)
        return
    if curves:
        shown = ", ".join(f"{c.key} (n={c.runs})" for c in curves)
        print(f"[hx] the parent run charts each group's mean over its seeds: {shown}")


def print_summary(uri: str, parent: str, config: DictConfig, log: bool = True) -> None:
    """Print the sweep's summary, the table ``hx-report`` would print for it (hx.analysis.report.sweep_summary),
    written under ``<sweep dir>/report/`` and, with ``log``, logged on the parent run (``report/<name>``).
    A summary that cannot be made is one line; the sweep's outcome does not depend on it."""
    from hx.analysis.report import sweep_summary

    try:
        name = sweep_summary(uri, parent, sweep_spec.preset_name(config), Path(config.hydra.sweep.dir) / "report",
                             config.tracking.experiment, log=log)
    except Exception as err:  # a summary never fails the sweep
        print(f"[hx] no sweep summary: {type(err).__name__}: {err}", file=sys.stderr)
        return
    if name is None:
        print("[hx] no sweep summary: no hx-report table reads this sweep's runs (none finished?)")
    else:
        print(f"[hx] the sweep's summary above is `hx-report {name} --parent {parent} --uri {uri}`")


def stop(err: BaseException, args: list[str]) -> int:
    """After a stop signal (``err``: :class:`SweepStopped` or KeyboardInterrupt) reached hx-run: end
    the sweep's parent run KILLED with the command that continues it (``hx-run`` and ``args``, the
    words the user typed), print one line saying so, and return the exit status (128 + signal).
    Without an open parent (stopped during start-up) nothing was logged, and an output directory in
    which nothing ran is removed."""
    from hx.run.job import remove_unused

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C more must not cut this short
    signum = err.signum if isinstance(err, SweepStopped) else signal.SIGINT
    name = "Ctrl-C" if signum == signal.SIGINT else signal.Signals(signum).name
    callback, sweep_dir, launch_dir = (_active.get(k) for k in ("callback", "sweep_dir", "launch_dir"))
    run = getattr(callback, "_run", None)
    _active.clear()
    if run is None:
        if sweep_dir is not None:
            remove_unused(sweep_dir, launch_dir or Path.cwd())
        print(f"[hx] interrupted ({name}) before any run was opened; nothing was logged", file=sys.stderr)
        return 128 + signum
    command = shlex.join(["hx-run", *args])
    try:
        run.set_tag(STOPPED_TAG, f"stopped by {name}; continue with: {command}")
        run.end("KILLED")
    except Exception as problem:  # the store is away: the rerun reopens the parent all the same
        print(f"[hx] the parent run could not be marked KILLED ({type(problem).__name__}: {problem})", file=sys.stderr)
    if sweep_dir is not None:
        sweep_state.set_status(sweep_dir, "KILLED")
    print(f"[hx] sweep stopped ({name}): parent run {run.run_id} is KILLED and no further job starts; the same "
          f"command continues it (finished jobs are reported, the stopped one resumes): {command}", file=sys.stderr)
    return 128 + signum


def parent_run_id(sweep_dir: str | os.PathLike | None) -> str | None:
    if sweep_dir is None:
        return None
    path = Path(sweep_dir) / PARENT_ID_FILE
    return path.read_text().strip() if path.is_file() else None
