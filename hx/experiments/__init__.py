"""Experiments: the loops. `run_experiment` runs the class ``experiment._target_`` names
(hx.experiments.base.Experiment) inside the job's MLflow run (hx.run.lifecycle)."""
from __future__ import annotations

from omegaconf import DictConfig


def run_experiment(cfg: DictConfig) -> float | None:
    """Run the configured experiment as this job, tracked in MLflow."""
    from hydra.utils import get_class

    from hx.run.lifecycle import run_tracked

    return run_tracked(cfg, get_class(cfg.experiment._target_).run)
