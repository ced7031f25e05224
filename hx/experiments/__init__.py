"""Experiments: the loops. `run_experiment` sets up tracking and dispatches by experiment.name."""
from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from hx import tracking
from hx.checkpoint import Preempted
from hx.config import choices
from hx.resume import begin, prepare
from hx.validation import check_store_references


def _experiments():
    from hx.experiments import explore, explore_continuous, transfer

    def explore_any(cfg, run, out_dir, resume):
        family = explore.run if cfg.env.family == "discrete" else explore_continuous.run
        return family(cfg, run, out_dir, resume)

    return {"explore": explore_any, "transfer": transfer.run}


def run_experiment(cfg: DictConfig) -> float | None:
    """Open the job's MLflow run (or reopen the one a killed job left in the same output directory,
    hx.resume), run the experiment in it, close it FINISHED or FAILED (KILLED when preempted)."""
    hydra_cfg = HydraConfig.get() if HydraConfig.initialized() else None
    launch_dir = hydra_cfg.runtime.cwd if hydra_cfg else str(Path.cwd())
    out_dir = Path(hydra_cfg.runtime.output_dir) if hydra_cfg else Path.cwd()
    overrides = list(hydra_cfg.overrides.task) if hydra_cfg else []
    sweep_dir = hydra_cfg.sweep.dir if hydra_cfg and hydra_cfg.mode == RunMode.MULTIRUN else None

    picked = choices()
    method = cfg.method.name
    tags = {
        "method": method,
        "env": cfg.env.name,
        "model": cfg.model.name,
        "reward": cfg.reward.name,
        "policy": cfg.policy.name,
        "experiment": cfg.experiment.name,
        "seed": str(cfg.seed),
        "scale": cfg.scale.name,
        "git_commit": tracking.git_commit(Path(__file__).resolve().parent),
        "overrides": " ".join(overrides),
    }
    tags.update({f"choice.{k}": str(v) for k, v in picked.items()})
    uri = tracking.resolve_uri(cfg.tracking.uri, launch_dir)
    check_store_references(cfg, uri)
    resume = prepare(cfg, out_dir, lambda run_id: tracking.run_status(uri, run_id))
    run = tracking.Run(
        uri,
        cfg.tracking.experiment,
        run_name=f"{method}-{cfg.env.name}-s{cfg.seed}",
        tags=tags,
        parent_run_id=tracking.parent_run_id(sweep_dir),
        artifact_location=tracking.artifact_root(uri, cfg.tracking.artifact_root),
        resume_run_id=resume.run_id,
    )
    begin(resume, cfg, run.run_id, out_dir)
    if resume.run_id:
        where = f"env step {resume.step}" if resume.resumed else "the start (no usable checkpoint)"
        run.set_tag("hx.resumed_from", where)
        print(f"[hx] resuming MLflow run {run.run_id} from {where}")
    resolved = OmegaConf.to_container(cfg, resolve=True)
    run.log_params(tracking.flatten(resolved))
    for path in tracking.write_run_files(out_dir / "hx", cfg, overrides):
        run.log_artifact(path)

    experiment = _experiments()[cfg.experiment.name]
    start = time.time()
    try:
        result = experiment(cfg, run, out_dir, resume)
    except (Preempted, SystemExit) as err:  # SystemExit: submitit requeues the job after our checkpoint
        why = str(err) if isinstance(err, Preempted) else f"exit {err.code} after the checkpoint (submitit requeues)"
        run.set_tag("hx.preempted", why)
        run.end("KILLED")
        print(f"[hx] {why}. Rerun the same command (same output directory {out_dir}) to resume.", file=sys.stderr)
        raise
    except BaseException as err:
        run.set_tag("error", f"{type(err).__name__}: {err}"[:5000])
        (out_dir / "hx" / "error.txt").write_text(traceback.format_exc())
        run.log_artifact(out_dir / "hx" / "error.txt")
        run.end("KILLED" if isinstance(err, KeyboardInterrupt) else "FAILED")
        raise
    finally:
        resume.checkpoints.restore_signal_handlers()
    run.end("FINISHED")
    resume.checkpoints.clear()
    print(
        f"[hx] done in {time.time() - start:.0f} s. MLflow run '{run.name}' ({run.run_id}) in experiment "
        f"'{cfg.tracking.experiment}' at {uri}\n"
        f"[hx] open it: `make ui`, then {run.link()}   (runs table: {tracking.ui_link(run.experiment_id)})"
    )
    return result
