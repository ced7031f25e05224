"""The contract of an experiment: its keys' rules, its checks across the config, the real env steps
a job takes, the store run it reads, and its loop.

``conf/experiment/<name>.yaml`` names its class in ``_target_``; start-up validation, the dry run
and the run lifecycle call these classmethods through it and never read ``experiment.name``. This
module imports no torch: it is the base of the experiments' contracts (hx.experiments.contracts),
which validation reads without importing the loops.
A new experiment subclasses :class:`Experiment` and overrides what differs; ``run`` has no default.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from omegaconf import DictConfig

from hx.core.config import values
from hx.core.params import Declared, Int, Rule, refuse

if TYPE_CHECKING:
    from hx.core.checkpoint import Resume
    from hx.store.tracking import Run


class Experiment(Declared):
    """Base of the experiments: the keys of ``experiment.*`` every one of them has.

    Attributes:
        reused_run_key: the config key holding the id of an earlier run in the store that a job
            reuses (None: it reuses none); checked before the job's own run opens
            (:func:`hx.run.store_checks.check_store_references`).
        reused_run_artifacts: the artifacts that run must have.
        uses_task_agent: it trains the ``task_agent`` group's agent (checked at start-up).
    """

    GROUP = "experiment"
    reused_run_key: ClassVar[str | None] = None
    reused_run_artifacts: ClassVar[tuple[str, ...]] = ()
    uses_task_agent: ClassVar[bool] = False

    @classmethod
    def check(cls, cfg: DictConfig) -> None:
        """Raise :class:`hx.core.params.ConfigError` for what cannot work; before any compute. The
        diagnostics keys are declared by the classes that take them."""
        from hx.envs import env_class
        from hx.experiments.contracts import VideosContract
        from hx.sb3.sac_settings import TrainLogContract

        exp = values(cfg.experiment)
        cls.check_params(exp)
        TrainLogContract.check_params(exp)
        VideosContract.check_params(exp)
        if exp.get("video"):
            VideosContract.check_env(cfg.env.name, env_class(cfg.env.id))

    @classmethod
    def env_steps(cls, cfg: DictConfig) -> int:
        """The real env steps a job takes (an upper bound where it may stop early)."""
        raise NotImplementedError

    @classmethod
    def run(cls, cfg: DictConfig, mlflow_run: Run, out_dir: Path, resume: Resume | None = None) -> float:
        """Run the experiment inside the job's MLflow run; the final metric."""
        raise NotImplementedError


class Steps(Experiment):
    """An experiment with an exploration stage counted in env steps, a random warm-up first."""

    PARAMS: ClassVar[Mapping[str, Rule]] = {"steps": Int(1), "warmup_steps": Int(0), "log_every": Int(1)}

    @classmethod
    def check_steps(cls, cfg: DictConfig) -> None:
        exp = cfg.experiment
        if exp.warmup_steps >= exp.steps:
            refuse("experiment.warmup_steps", exp.warmup_steps,
                   f"expected fewer random warm-up steps than experiment.steps={exp.steps}")
