"""`hx-run`: compose the config tree, validate it, dispatch to an experiment, log to MLflow."""
from __future__ import annotations

import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import hydra
from omegaconf import DictConfig

from hx import config_dir
from hx.core import searchpath

if TYPE_CHECKING:
    from hx.run.job import Job


def _run(cfg: DictConfig) -> float | None:
    """Validate and run one job. In a multirun a failing job is recorded and the sweep goes on
    (hx.run.failures); the sweep's end reports every failed job and exits non-zero."""
    from hx.core.checkpoint import Preempted
    from hx.core.config import ConfigError
    from hx.core.console import get as get_log
    from hx.core.nonfinite import Diverged
    from hx.run.job import Job, remove_unused

    log = get_log("hx.cli")
    job = Job.current()  # the one reading of Hydra's job; handed down from here
    if job.sweep_dir is None:
        try:
            _check_not_a_sweep(job)
            return _validate_and_run(cfg, job)
        except ConfigError as err:
            log.error(f"hx-run: invalid configuration\n{err}")
            remove_unused(job.out_dir, job.launch_dir)  # a refusal leaves no outputs/<date>/<time>
            raise SystemExit(2) from None
        except Preempted as err:  # checkpoint saved; the shell sees the signal's usual status
            raise SystemExit(128 + err.signum) from None
        except KeyboardInterrupt:  # before the run's own handlers (a run's is closed in hx.run.lifecycle)
            log.warning("[hx] interrupted (Ctrl-C) before any run was opened; nothing was logged")
            remove_unused(job.out_dir, job.launch_dir)
            raise SystemExit(130) from None
        except Diverged as err:
            log.error(f"hx-run: {err}\n[hx] the MLflow run is marked FAILED")
            raise SystemExit(1) from None
    from hx.run.sweep_state import SweepStopped

    try:
        return _validate_and_run(cfg, job)
    except Preempted as err:  # the whole process is being stopped: so is the sweep
        raise SweepStopped(err.signum) from None
    except KeyboardInterrupt:  # in the job's start-up: the sweep stops all the same
        raise SweepStopped(signal.SIGINT) from None
    except (SweepStopped, GeneratorExit, SystemExit):  # SystemExit: e.g. submitit requeueing the job
        raise
    except BaseException as err:  # the other jobs still run
        from hx.run.failures import record_failure, report_job_failure

        record_failure(job.sweep_dir, job.number, list(job.overrides), err)
        report_job_failure(job.number, err)
        return None


def _check_not_a_sweep(job: Job) -> None:
    """A sweep preset (``paper=chain``: ``hydra.sweeper.params``) run without ``-m`` would
    silently run one job of it: refuse, with the command that runs the sweep."""
    import shlex

    from hx.core.config import ConfigError

    if job.sweep_params:
        command = " ".join(shlex.quote(w) for w in ("hx-run", "-m", *job.overrides))
        raise ConfigError(
            f"this config is a sweep over {', '.join(job.sweep_params)} (hydra.sweeper.params), and hx-run "
            f"without -m would run one job of it; run the sweep with: {command}"
        )


def _validate_and_run(cfg: DictConfig, job: Job) -> float | None:
    # Imported here so that `hx-run --help` stays fast.
    from hx.cli.validation import validate
    from hx.run.job import remove_unused
    from hx.run.lifecycle import run_tracked

    validate(cfg, job.overrides)
    if cfg.get("dry_run"):
        from hx.run.dry_run import describe_job

        describe_job(cfg, job)
        if job.sweep_dir is None:  # a sweep's job directories go at the sweep's end (hx.run.sweep_parent)
            remove_unused(job.out_dir, job.launch_dir)
        return None
    return run_tracked(cfg, job)


def main() -> None:
    args = sys.argv[1:]
    if "--help" in args or "-h" in args:  # hx's own page: one line per option, internal groups hidden
        from hx.cli.help import text

        print(text(config_dir(), searchpath.searched(args)))
        return
    from hx.cli.overrides import CommandLineKeys, checked_if_composition_fails, refuse
    from hx.cli.run_mode import command_line_mode

    keys = CommandLineKeys(args, config_dir())  # for one job, Hydra's composition checks its keys
    problem = searchpath.environment_problem() or keys.before_hydra()
    if problem:
        refuse(problem)
    from hx.run.sweep_state import SweepStopped, continued

    typed, (args, found) = list(args), continued(args, Path.cwd())  # the same command continues a stopped sweep
    if found is not None:
        sys.argv[1:] = args
        print(f"[hx] continuing the stopped sweep in {found} (the same overrides; rerun=true starts a new sweep)")
    try:
        # Hydra composes once for the job: not once more for hydra.mode, nor once before it for the keys
        with command_line_mode(args), checked_if_composition_fails(keys):
            hydra.main(config_path=config_dir(), config_name="config", version_base="1.3")(_run)()
    except (KeyboardInterrupt, SweepStopped) as err:  # a Ctrl-C anywhere: one line, the parent run closed
        from hx.run.sweep_parent import stop

        raise SystemExit(stop(err, typed)) from None
    if ("--cfg" in args or "-c" in args) and "--resolve" not in args:
        print("[hx] ${...} interpolations are shown as written; add --resolve for their values", file=sys.stderr)


if __name__ == "__main__":
    main()
