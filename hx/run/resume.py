"""Resume: rerunning a command with the same output directory continues the run that died there.

A job writes ``<output dir>/hx/mlflow_run_id`` when its MLflow run opens, and its loop writes
checkpoints to ``<output dir>/hx/checkpoints`` (:mod:`hx.core.checkpoint`). On start, a job that finds
a usable checkpoint reopens that MLflow run and continues from the checkpoint's step; one that finds
only the id of an unfinished run reopens it and starts over (the steps it logged before are not
logged again). A checkpoint made with another configuration is refused with the keys that differ.
Once a run finishes its checkpoints are removed, and a later rerun there runs nothing: it reports
the finished run (``Resume.finished``), unless ``rerun=true`` asks for a new MLflow run or the
configuration differs from the finished run's (other overrides into the same directory: a new run).
"""
from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from hx.core.checkpoint import STOP_WAIT_S, Checkpoints, Resume
from hx.core.config import ConfigError, values
from hx.core.paths import hx_dir

RUN_ID_FILE = "mlflow_run_id"
#: Keys that do not change what a run computes: a resume may change them (a longer retry window
#: for a server being moved, checkpoints kept more or less often).
RESUME_MAY_CHANGE = ("tracking.retry_timeout_s", "tracking.startup_wait_s", "checkpoint.every", "checkpoint.keep",
                     "checkpoint.stop_wait_s", "rerun")


def _diff(saved: dict, current: dict, prefix: str = "") -> list[str]:
    keys = sorted(set(saved) | set(current))
    out = []
    for key in keys:
        if f"{prefix}{key}" in RESUME_MAY_CHANGE:
            continue
        a, b = saved.get(key, "<missing>"), current.get(key, "<missing>")
        if isinstance(a, dict) and isinstance(b, dict):
            out.extend(_diff(a, b, f"{prefix}{key}."))
        elif a != b:
            out.append(f"{prefix}{key}: checkpoint {a!r}, now {b!r}")
    return out


def _same_config(files: Path, cfg: DictConfig) -> bool:
    """Whether the finished run of this directory had this configuration (its ``config.yaml``); a
    directory without one counts as the same. Other overrides into the directory start a new run."""
    saved = files / "config.yaml"
    if not saved.is_file():
        return True
    before = values(OmegaConf.load(saved), resolve=False)
    return not _diff(before, values(cfg))


def _saved_overrides(files: Path) -> list[str] | None:
    """The overrides the directory's run was started with (its ``overrides.yaml``), if recorded."""
    saved = files / "overrides.yaml"
    if not saved.is_file():
        return None
    loaded = OmegaConf.to_container(OmegaConf.load(saved))
    return [str(o) for o in loaded] if isinstance(loaded, list) else None


def refusal(out_dir: Path, step: int, differences: list[str], saved_overrides: list[str] | None,
            overrides: tuple[str, ...] | None, saved_commit: str | None, commit: str | None) -> str:
    """Why a checkpoint cannot be resumed, and what to do instead: rerun the command that started it
    (when other overrides were given) or, when the very same overrides now give another configuration,
    say that the code or its defaults changed since the checkpoint was written (with both commits)."""
    head = (f"the output directory {out_dir} holds a checkpoint (env step {step}) of a run with another "
            "configuration, so it cannot be resumed with this one:\n  " + "\n  ".join(differences[:20]))
    elsewhere = "give another output directory (hydra.run.dir=...) to start a new run"
    if saved_overrides is None or overrides is None:
        return f"{head}\nRerun with the overrides it was started with to resume it, or {elsewhere}"
    if sorted(saved_overrides) != sorted(overrides):
        started = " ".join(["hx-run", *saved_overrides, f"hydra.run.dir={out_dir}"])
        return f"{head}\nIt was started with: {started}\nRerun that to resume it, or {elsewhere}"
    if saved_commit and saved_commit == commit and not commit.endswith("-dirty"):
        return (f"{head}\nThese are the overrides the run was started with, at the same commit ({commit}), so "
                "something outside them changed the configuration (an environment variable the config reads, "
                f"or a config file outside the package): restore it to resume, or {elsewhere}")
    written = f"commit {saved_commit}" if saved_commit else "a commit the checkpoint does not record"
    return (f"{head}\nThese are the overrides the run was started with, so the code or its defaults changed "
            f"since the checkpoint was written (at {written}; this code is at commit {commit or 'unknown'}). "
            f"Resume it from a checkout of that commit, or {elsewhere}")


def prepare(cfg: DictConfig, out_dir: Path, run_status, overrides: tuple[str, ...] | None = None,
            commit: str | None = None) -> Resume:
    """Read the output directory: which MLflow run to continue, and from which checkpoint.

    Args:
        cfg: the job's config (``checkpoint.every``, ``checkpoint.keep``, ``checkpoint.stop_wait_s``).
        out_dir: the job's output directory.
        run_status: ``run_id -> status or None`` (None: no such run in the store).
        overrides: the job's command-line overrides, and
        commit: the commit of this code; with both, the refusal of a checkpoint made with another
            configuration says whether other overrides or other code made the difference.
    """
    files = hx_dir(out_dir)
    checkpoints = Checkpoints(files / "checkpoints", every=cfg.checkpoint.every, keep=cfg.checkpoint.keep,
                              stop_wait_s=cfg.checkpoint.get("stop_wait_s", STOP_WAIT_S))
    id_file = files / RUN_ID_FILE
    run_id = id_file.read_text().strip() if id_file.is_file() else None
    status = run_status(run_id) if run_id else None
    if run_id and status == "FINISHED" and not cfg.get("rerun") and _same_config(files, cfg):
        return Resume(None, checkpoints, finished=run_id)  # done already: a rerun is reported, not run
    if run_id and status in (None, "FINISHED"):
        run_id = None  # gone from the store, or finished and rerun=true: this is a new run
        checkpoints.clear()
    found = checkpoints.load_latest() if run_id else None
    if found is None:
        return Resume(run_id, checkpoints)
    step, payload = found
    current = values(cfg)
    differences = _diff(payload["config"], current)
    if differences:
        raise ConfigError(refusal(out_dir, step, differences, _saved_overrides(files), overrides,
                                  payload.get("commit"), commit))
    return Resume(payload["run_id"], checkpoints, step, payload["experiment"], payload["rng"])


def begin(resume: Resume, cfg: DictConfig, run_id: str, out_dir: Path, commit: str = "unknown") -> None:
    """Record the run's id in its output directory and give the checkpoints their header (the run's
    id, its resolved config and the commit of the code that writes them). The stop signals' handlers
    are installed before the run opens (:func:`hx.run.lifecycle.run_tracked`), so that a Ctrl-C while
    it opens cannot leave a run half made."""
    files = hx_dir(out_dir)
    files.mkdir(parents=True, exist_ok=True)
    (files / RUN_ID_FILE).write_text(run_id)
    resume.checkpoints.header = {"run_id": run_id, "config": OmegaConf.to_container(cfg, resolve=True),
                                 "commit": commit}
