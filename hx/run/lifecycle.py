"""A job's MLflow run from start to end: open it (or reopen the one a killed job left in the same
output directory, :mod:`hx.run.resume`), record what reproduces it, run the experiment inside it, close
it FINISHED, FAILED or KILLED, and tell the user where everything is."""
from __future__ import annotations

import signal
import time
import traceback
from pathlib import Path
from typing import Any

from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf

from hx.core.checkpoint import Preempted, Resume
from hx.core.console import get as get_log
from hx.run import provenance, sweep_parent
from hx.run.job import Job
from hx.run.resume import begin, prepare
from hx.run.store_checks import check_store_references
from hx.run.sweep_state import SweepStopped
from hx.store import tracking

log = get_log(__name__)
RESULT_TAG = "hx.result"  # the experiment's return value (a sweeper's objective), reported by a rerun
RESUMED_COMMITS_TAG = "hx.resumed_commits"  # the code of each resume, when a run was continued
ERROR_FILE = "error.txt"  # in <output dir>/hx: the traceback of a run that failed (logged as an artifact)

def _tags(cfg: DictConfig, job: Job, commit: str) -> dict[str, str]:
    tags = {
        "method": cfg.method.name,
        "env": cfg.env.name,
        "model": cfg.model.name,
        "reward": cfg.reward.name,
        "policy": cfg.policy.name,
        "task_agent": cfg.task_agent.name,
        "experiment": cfg.experiment.name,
        "seed": str(cfg.seed),
        "scale": cfg.scale.name,
        "git_commit": commit,
        "overrides": " ".join(job.overrides),
        "hx.output_dir": str(job.out_dir.resolve()),
    }
    tags.update({f"choice.{k}": str(v) for k, v in job.choices.items()})
    tags.update(provenance.source_tags(commit))
    return tags


def resumed_commits(run: tracking.Run, commit: str) -> str:
    """The commits of the code that continued this run, oldest first, with ``commit`` added: the
    ``git_commit`` tag is the code that started it, and a resume under other code must not hide."""
    commits = run.resumed_tags.get(RESUMED_COMMITS_TAG, "").split()
    return " ".join(commits if commits and commits[-1] == commit else [*commits, commit])


def run_name(cfg: DictConfig, resume: Resume, job: Job | None = None) -> str:
    """``<method>[+group=option...]-<env>-s<seed>-<experiment>``, and ``-resumed`` once a job was
    continued, so that explore runs, transfers, resumed runs and the options a command picks beyond
    its method's preset (:meth:`Job.departures`: ``disagreement+reward=maxmin``) are told apart."""
    method = "+".join([cfg.method.name, *(job.departures() if job is not None else [])])
    name = f"{method}-{cfg.env.name}-s{cfg.seed}-{cfg.experiment.name}"
    return f"{name}-resumed" if resume.run_id else name


def open_run(cfg: DictConfig, job: Job, uri: str, resume: Resume, commit: str) -> tracking.Run:
    """The job's MLflow run, opened or reopened, with its params and reproducibility files logged."""
    run = tracking.Run(
        uri,
        cfg.tracking.experiment,
        run_name=run_name(cfg, resume, job),
        tags=_tags(cfg, job, commit),
        parent_run_id=sweep_parent.parent_run_id(job.sweep_dir),
        artifact_location=tracking.artifact_root(uri, cfg.tracking.artifact_root),
        resume_run_id=resume.run_id,
    )
    begin(resume, cfg, run.run_id, job.out_dir, commit)
    if resume.run_id:
        where = f"env step {resume.step}" if resume.resumed else "the start (no usable checkpoint)"
        run.set_tag("hx.resumed_from", where)
        run.set_tag(RESUMED_COMMITS_TAG, resumed_commits(run, commit))
        tracking.retry_locked(run.client.update_run, run.run_id, name=run.name)
        log.info(f"[hx] resuming MLflow run {run.run_id} from {where}")
    params = tracking.flatten(OmegaConf.to_container(cfg, resolve=True))
    params.update(provenance.runtime(str(cfg.device)))
    run.log_params(params)
    for path in provenance.write_run_files(job.hx_dir, cfg, list(job.overrides)):
        run.log_artifact(path)
    log.info(f"[hx] MLflow run '{run.name}' ({run.run_id}) in experiment '{cfg.tracking.experiment}' at {uri}\n"
             f"[hx] output directory {job.out_dir}; if stopped, resume with: {job.rerun_command()}")
    return run


def report_finished(done, uri: str, job: Job) -> float | None:
    """A rerun into the directory of a finished run: say what it measured, run nothing; its result."""
    run_id = done.info.run_id
    finals = {k: v for k, v in sorted(done.data.metrics.items()) if k.startswith("final_")}
    measured = ", ".join(f"{k}={v:.4g}" for k, v in finals.items()) or "no final_* metric"
    log.info(f"[hx] MLflow run '{done.info.run_name}' ({run_id}) in {job.out_dir} already FINISHED: {measured}; "
             f"nothing was run (rerun=true starts a new run there)\n"
             f"[hx] open it: {tracking.ui_hint(uri, done.info.experiment_id, run_id)}")
    result = done.data.tags.get(RESULT_TAG)
    return float(result) if result not in (None, "None") else None


def stopped(run: tracking.Run, job: Job, why: str) -> None:
    """Close a job's run KILLED after a stop signal, and say so: a single run with the command that
    resumes it, a sweep's job without (the sweep's own line gives the command that continues it)."""
    run.set_tag("hx.preempted", why)
    run.end("KILLED")
    if job.sweep_dir is None:
        log.warning(f"[hx] {why}. Resume with: {job.rerun_command()}")
    else:
        log.warning(f"[hx] job #{job.number}: {why}")


def set_threads(threads: int | None) -> None:
    """Give torch ``threads`` intra-op threads for this job (``threads: null``: leave torch's default)."""
    if threads is None:
        return
    import torch

    torch.set_num_threads(int(threads))


def run_tracked(cfg: DictConfig, job: Job) -> float | None:
    """Run the experiment ``experiment._target_`` names (its class's
    :meth:`hx.experiments.base.Experiment.run`) inside the job's MLflow run and close the run with the
    outcome; a job whose run finished already in its output directory is reported instead
    (:func:`report_finished`)."""
    uri = tracking.resolve_uri(cfg.tracking.uri, job.launch_dir)
    check_store_references(cfg, uri)  # before the class is imported (torch): a refusal prints without it
    experiment_cls: Any = get_class(cfg.experiment._target_)  # an hx.experiments.base.Experiment, loaded at run time
    experiment = experiment_cls.run
    commit = provenance.git_commit(Path(__file__).resolve().parent)
    resume = prepare(cfg, job.out_dir, lambda run_id: tracking.run_status(uri, run_id), job.overrides, commit)
    if resume.finished:
        from mlflow.tracking import MlflowClient

        done = tracking.retry_locked(MlflowClient(tracking_uri=uri).get_run, resume.finished)
        if done.data.tags.get("overrides") == " ".join(job.overrides):  # the same command: done already
            return report_finished(done, uri, job)
        resume = Resume(None, resume.checkpoints)  # other overrides into this directory: a new run
    set_threads(cfg.get("threads"))  # before the run records runtime.torch_threads
    stops = resume.checkpoints
    stops.install_signal_handlers()  # first: a Ctrl-C while the run opens stops it once it is open
    try:
        run = open_run(cfg, job, uri, resume, commit)
    except BaseException:
        stops.restore_signal_handlers()
        raise
    start = time.time()
    try:
        if stops.stop_signal is not None:  # it came while the run opened: stop before any step
            raise Preempted(stops.stop_signal, resume.step or 0, saved=False, why="it came before the first step")
        result = experiment(cfg, run, job.out_dir, resume)
    except (Preempted, SystemExit) as err:  # SystemExit: submitit requeues the job after our checkpoint
        why = str(err) if isinstance(err, Preempted) else f"exit {err.code} after the checkpoint (submitit requeues)"
        stopped(run, job, why)
        raise
    except KeyboardInterrupt:  # a second Ctrl-C before the checkpoint: stopped, not failed
        why = "interrupted (Ctrl-C twice) before its checkpoint; a rerun continues from the last one"
        stopped(run, job, why)
        raise Preempted(signal.SIGINT, stops.last_saved, saved=False, why="Ctrl-C twice") from None
    except BaseException as err:
        run.set_tag("error", f"{type(err).__name__}: {err}"[:5000])
        error_file = job.hx_dir / ERROR_FILE
        error_file.write_text(traceback.format_exc())
        run.log_artifact(error_file)
        run.end("FAILED")
        raise
    finally:
        resume.checkpoints.restore_signal_handlers()
    run.set_tag(RESULT_TAG, str(result))
    run.end("FINISHED")
    resume.checkpoints.clear()
    (job.hx_dir / ERROR_FILE).unlink(missing_ok=True)  # an earlier attempt's, resumed and now finished
    log.info(
        f"[hx] done in {time.time() - start:.0f} s. MLflow run '{run.name}' ({run.run_id}) in experiment "
        f"'{cfg.tracking.experiment}' at {run.uri}\n"
        f"[hx] open it: {tracking.ui_hint(run.uri, run.experiment_id, run.run_id)}\n"
        f"[hx] runs table: {tracking.ui_link(run.uri, run.experiment_id)}; files in {job.out_dir}"
    )
    if stops.stop_signal is not None and job.sweep_dir is not None:  # it finished before it could stop
        raise SweepStopped(stops.stop_signal)  # the sweep starts no further job
    return result
