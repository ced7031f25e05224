"""The job being run, as Hydra launched it: where it was launched, its output directory, its
overrides, sweep and config choices. Read from HydraConfig once, here (:meth:`Job.current`, called by
hx-run once per job); everything below is handed the :class:`Job`."""
from __future__ import annotations

import shlex
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from hx.core import searchpath as user_dirs
from hx.core.paths import hx_dir

#: Groups the run's name already says (env, experiment) or that name no option (its seed, its scale),
#: and the paper's sweep preset, which its parent run's name says.
NAMED_GROUPS = ("env", "method", "experiment", "scale", "paper")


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
        (directory / "multirun.yaml").unlink(missing_ok=True)  # a sweep stopped before Hydra wrote it has none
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
        overrides: the job's own command-line overrides (a sweep job: its combination), led by
            ``hydra.searchpath=[...]`` when the user's config directories were searched (given on
            the command line or by ``HX_CONFIG_PATH``): what reruns it, recorded with its run.
        sweep_dir: the sweep's directory in a multirun, else None.
        number: the job's number in its sweep (0 for a single run).
        choices: the option picked in each config group (method, env, model, ...).
        sweep_params: the keys a sweep preset sweeps (``hydra.sweeper.params``; hx-run without ``-m``
            refuses such a preset).
        searchpath: the user's config directories searched beyond hx's ``conf/`` (``file://...``).
    """

    launch_dir: Path
    out_dir: Path
    overrides: tuple[str, ...] = ()
    sweep_dir: Path | None = None
    number: int = 0
    choices: Mapping[str, str] = field(default_factory=dict, hash=False)
    sweep_params: tuple[str, ...] = ()
    searchpath: tuple[str, ...] = ()

    @classmethod
    def current(cls) -> Job:
        """The job Hydra is running (outside Hydra: the working directory, no overrides)."""
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        if not HydraConfig.initialized():
            return cls(Path.cwd(), Path.cwd())
        hydra_cfg = HydraConfig.get()
        multirun = hydra_cfg.mode == RunMode.MULTIRUN
        sources = hydra_cfg.runtime.config_sources
        searched = tuple(user_dirs.unique(f"{s.schema}://{s.path}" for s in sources
                                          if s.provider in (user_dirs.PROVIDER, user_dirs.COMMAND_LINE)))
        recorded = user_dirs.override(searched)
        return cls(
            launch_dir=Path(hydra_cfg.runtime.cwd),
            out_dir=Path(hydra_cfg.runtime.output_dir),
            overrides=(*([recorded] if recorded else []), *hydra_cfg.overrides.task),
            sweep_dir=Path(hydra_cfg.sweep.dir) if multirun else None,
            number=int(hydra_cfg.job.num) if multirun else 0,
            choices={k: v for k, v in hydra_cfg.runtime.choices.items()  # an unpicked paper=null is no choice
                     if not k.startswith("hydra") and v is not None},
            sweep_params=tuple(hydra_cfg.sweeper.get("params") or {}),
            searchpath=searched,
        )

    @property
    def hx_dir(self) -> Path:
        """hx's files in the output directory (:func:`hx_dir`)."""
        return hx_dir(self.out_dir)

    def rerun_command(self) -> str:
        """The command that resumes this job where it stopped (its checkpoint, its MLflow run)."""
        words = ["hx-run", *self.overrides, f"hydra.run.dir={self.out_dir}"]
        return " ".join(shlex.quote(w) for w in words)

    def departures(self) -> list[str]:
        """The options this job's command picks that its method's preset does not: ``reward=maxmin``
        for ``method=disagreement reward=maxmin`` (the preset picks reward=variance), in the order
        typed. Groups the run's name already says (:data:`NAMED_GROUPS`) and Hydra's are left out."""
        preset = self._preset_choices()
        out = []
        for word in self.overrides:
            group, _, option = word.partition("=")
            if group in self.choices and group not in NAMED_GROUPS and preset.get(group) != option:
                out.append(f"{group}={option}")
        return out

    def _preset_choices(self) -> dict[str, str]:
        """The options the method's preset file picks (its ``override /group: option`` defaults),
        read from hx's config tree or the user's directories, wherever the method is."""
        from omegaconf import OmegaConf

        from hx import config_dir

        method = self.choices.get("method")
        dirs = [Path(config_dir()), *(Path(e.removeprefix("file://")) for e in self.searchpath
                                      if e.startswith("file://"))]
        found = next((d / "method" / f"{method}.yaml" for d in dirs if (d / "method" / f"{method}.yaml").is_file()),
                     None)
        if method is None or found is None:
            return {}
        loaded = OmegaConf.to_container(OmegaConf.load(found))
        defaults = (loaded.get("defaults") if isinstance(loaded, dict) else None) or []
        picked = {}
        for entry in defaults:
            for key, option in (entry.items() if isinstance(entry, dict) else ()):
                picked[str(key).removeprefix("override ").strip().lstrip("/")] = str(option)
        return picked
