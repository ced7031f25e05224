"""The job being run, as Hydra launched it: where it was launched, its output directory, its
overrides and sweep. Read from HydraConfig once, here; everything below takes a :class:`Job`."""
from __future__ import annotations

import shlex
from dataclasses import dataclass
from pathlib import Path


def hx_dir(out_dir: str | Path) -> Path:
    """Where hx keeps its files in a job's output directory: the MLflow run id, checkpoints, the
    reproducibility files, figures and videos before they are logged."""
    return Path(out_dir) / "hx"


@dataclass(frozen=True)
class Job:
    """One hx-run job.

    Attributes:
        launch_dir: where hx-run was started (relative paths and the default store resolve there).
        out_dir: the job's output directory; rerunning with it resumes the job.
        overrides: the job's own command-line overrides (a sweep job: its combination).
        sweep_dir: the sweep's directory in a multirun, else None.
        number: the job's number in its sweep (0 for a single run).
    """

    launch_dir: Path
    out_dir: Path
    overrides: tuple[str, ...] = ()
    sweep_dir: Path | None = None
    number: int = 0

    @classmethod
    def current(cls) -> Job:
        """The job Hydra is running (outside Hydra: the working directory, no overrides)."""
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        if not HydraConfig.initialized():
            return cls(Path.cwd(), Path.cwd())
        hydra_cfg = HydraConfig.get()
        multirun = hydra_cfg.mode == RunMode.MULTIRUN
        return cls(
            launch_dir=Path(hydra_cfg.runtime.cwd),
            out_dir=Path(hydra_cfg.runtime.output_dir),
            overrides=tuple(hydra_cfg.overrides.task),
            sweep_dir=Path(hydra_cfg.sweep.dir) if multirun else None,
            number=int(hydra_cfg.job.num) if multirun else 0,
        )

    @property
    def hx_dir(self) -> Path:
        """hx's files in the output directory (:func:`hx_dir`)."""
        return hx_dir(self.out_dir)

    def rerun_command(self) -> str:
        """The command that resumes this job where it stopped (its checkpoint, its MLflow run)."""
        words = ["hx-run", *self.overrides, f"hydra.run.dir={self.out_dir}"]
        return " ".join(shlex.quote(w) for w in words)
