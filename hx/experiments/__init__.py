"""Experiments: the loops. `run_experiment` picks the loop by experiment.name and runs it inside
the job's MLflow run (hx.lifecycle)."""
from __future__ import annotations

from omegaconf import DictConfig


def _experiments():
    from hx.experiments import explore, explore_continuous, transfer

    def explore_any(cfg, run, out_dir, resume):
        family = explore.run if cfg.env.family == "discrete" else explore_continuous.run
        return family(cfg, run, out_dir, resume)

    return {"explore": explore_any, "transfer": transfer.run}


def run_experiment(cfg: DictConfig) -> float | None:
    """Run the configured experiment as this job, tracked in MLflow."""
    from hx.lifecycle import run_tracked

    return run_tracked(cfg, _experiments()[cfg.experiment.name])
