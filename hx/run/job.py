"""The job being run, as Hydra launched it: where it was launched, its output directory, its
overrides, sweep and config choices. Read from HydraConfig once, here (:meth:`Job.current`, called by
hx-run once per job); everything below is handed the :class:`Job`."""
from __future__ import annotations

import shlex
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from hx.core.paths import hx_dir


def _only_hydras(path: Path) -> bool:
    """Whether a directory holds nothing but what Hydra writes at a job's start (``.hydra/``, the
    job's log): no run, checkpoint or file of hx's was ever made there."""
    return path.is_dir() and all(p.name == ".hydra" or (p.is_file() and p.suffix == ".log") for p in path.iterdir())


def remove_unused(directory: str | Path, launch_dir: str | Path, also: tuple[str, ...] = ()) -> None:
    """Remove an output directory in which nothing ran (a refused job, a dry run), then its parents
    up to ``launch_dir`` while they are empty, so that a refusal leaves no ``outputs/<date>/<time>``.

    Args:
        directory: a job's output directory, or a sweep's (its job directories are looked at).
        launch_dir: where hx-run was started; never removed, nor anything outside it.
        also: names of files of hx's own to remove from ``directory`` first (a dry run's job list).
    """
    import shutil

    directory, launch_dir = Path(directory).resolve(), Path(launch_dir).resolve()
    if not directory.is_dir() or directory == launch_dir or launch_dir not in directory.parents:
        return
    for name in also:
        (directory / name).unlink(missing_ok=True)
    for child in [p for p in directory.iterdir() if p.is_dir() and p.name != ".hydra"]:
        if _only_hydras(child):  # a sweep's job directory
            shutil.rmtree(child)
    if not [p for p in directory.iterdir() if p.name != "multirun.yaml"]:  # a sweep's, all of whose jobs went
        (directory / "multirun.yaml").unlink()
    if not _only_hydras(directory):
        return
    shutil.rmtree(directory)
    for parent in directory.parents:
        if parent == launch_dir or launch_dir not in parent.parents or any(parent.iterdir()):
            return
        parent.rmdir()


@dataclass(frozen=True)
class Job:
    """One hx-run job.

    Attributes:
        launch_dir: where hx-run was started (relative paths and the default store resolve there).
        out_dir: the job's output directory; rerunning with it resumes the job.
        overrides: the job's own command-line overrides (a sweep job: its combination).
        sweep_dir: the sweep's directory in a multirun, else None.
        number: the job's number in its sweep (0 for a single run).
        choices: the option picked in each config group (method, env, model, ...).
        sweep_params: the keys a sweep preset sweeps (``hydra.sweeper.params``; hx-run without ``-m``
            refuses such a preset).
    """

    launch_dir: Path
    out_dir: Path
    overrides: tuple[str, ...] = ()
    sweep_dir: Path | None = None
    number: int = 0
    choices: Mapping[str, str] = field(default_factory=dict, hash=False)
    sweep_params: tuple[str, ...] = ()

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
            choices={k: v for k, v in hydra_cfg.runtime.choices.items() if not k.startswith("hydra")},
            sweep_params=tuple(hydra_cfg.sweeper.get("params") or {}),
        )

    @property
    def hx_dir(self) -> Path:
        """hx's files in the output directory (:func:`hx_dir`)."""
        return hx_dir(self.out_dir)

    def rerun_command(self) -> str:
        """The command that resumes this job where it stopped (its checkpoint, its MLflow run)."""
        words = ["hx-run", *self.overrides, f"hydra.run.dir={self.out_dir}"]
        return " ".join(shlex.quote(w) for w in words)
