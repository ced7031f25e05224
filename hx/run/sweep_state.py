"""Where a sweep runs, so that the same command continues it.

A sweep's directory defaults to ``multirun/<date>/<time>``: a new one for every command. Each sweep
records its overrides and how it ended in ``<sweep dir>/hx_sweep.json`` (``RUNNING``, ``KILLED``,
``FAILED``, ``FINISHED``). ``hx-run -m`` without ``hydra.sweep.dir`` then looks for the newest sweep
under ``multirun/`` with the same overrides (in any order): one that was stopped (a Ctrl-C, a
SIGTERM) or killed without a word is continued in its directory - its finished jobs are reported,
the others resume; one that ended (FINISHED, or FAILED: its failed jobs are listed, and a rerun
after a fix gives its directory or starts anew) is left alone and a new sweep starts, as before. A
sweep that another hx-run on this machine is running now is left alone too, and ``rerun=true``
always starts a new sweep. Nothing here imports MLflow or Hydra: it runs before Hydra composes anything.
"""
from __future__ import annotations

import json
import os
import signal
import socket
from pathlib import Path

STATE_FILE = "hx_sweep.json"
ROOT = "multirun"  # the default sweep directory's root (conf/config.yaml: multirun/<date>/<time>)
DIR_KEY = "hydra.sweep.dir"
MULTIRUN_FLAGS = ("-m", "--multirun")
ENDED = ("FINISHED", "FAILED")  # a sweep in one of these states is not continued by the same command


class SweepStopped(BaseException):
    """A job of a sweep was stopped by a signal (or finished after one came): the sweep stops
    (hx-run ends its parent run, :func:`hx.run.sweep_parent.stop`)."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"stopped by {signal.Signals(signum).name}")
        self.signum = signum


def task_overrides(args: list[str]) -> list[str]:
    """The config overrides among hx-run's arguments (Hydra's ``hydra.overrides.task``): the
    ``key=value`` words (and ``~key`` deletions) that are neither flags nor Hydra's own settings."""
    return [a for a in args if ("=" in a or a.startswith("~")) and not a.startswith("-")
            and not a.lstrip("+~").startswith(("hydra.", "hydra/"))]


def write(sweep_dir: str | os.PathLike, overrides: list[str], status: str) -> None:
    """Record the sweep's overrides and state (and, while RUNNING, which process runs it)."""
    state: dict[str, object] = {"overrides": list(overrides), "status": status}
    if status == "RUNNING":
        state.update(pid=os.getpid(), host=socket.gethostname())
    path = Path(sweep_dir) / STATE_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(state, indent=1))
    os.replace(tmp, path)


def set_status(sweep_dir: str | os.PathLike, status: str) -> None:
    """Change the recorded state of a sweep that recorded one."""
    state = read(Path(sweep_dir))
    if state is not None:
        write(sweep_dir, state["overrides"], status)


def read(sweep_dir: Path) -> dict | None:
    try:
        state = json.loads((sweep_dir / STATE_FILE).read_text())
    except (OSError, ValueError):
        return None
    ok = isinstance(state, dict) and isinstance(state.get("overrides"), list) and "status" in state
    return state if ok else None


def _running_here(state: dict) -> bool:
    """Whether the hx-run that records the sweep RUNNING is alive on this machine."""
    if state.get("status") != "RUNNING" or state.get("host") != socket.gethostname():
        return False
    try:
        os.kill(int(state.get("pid", 0)), 0)
    except (OSError, ValueError, OverflowError):
        return False
    return int(state["pid"]) != os.getpid()


def unfinished(launch_dir: Path, overrides: list[str]) -> Path | None:
    """The directory (relative to ``launch_dir``) of the newest sweep under ``multirun/`` with these
    overrides, when it was stopped or killed and no live hx-run is running it; else None."""
    wanted = sorted(overrides)
    sweeps = sorted((launch_dir / ROOT).glob(f"*/*/{STATE_FILE}"), key=lambda p: p.parent.relative_to(launch_dir))
    for path in reversed(sweeps):  # <date>/<time> names: the newest last
        state = read(path.parent)
        if state is None or sorted(map(str, state["overrides"])) != wanted:
            continue
        if state["status"] in ENDED or _running_here(state):
            return None
        return path.parent.relative_to(launch_dir)
    return None


def continued(args: list[str], launch_dir: Path) -> tuple[list[str], Path | None]:
    """``args`` with ``hydra.sweep.dir=<dir>`` added when they start a sweep whose same overrides
    left an unfinished sweep (:func:`unfinished`), and that directory (None: a new sweep)."""
    if not any(a in MULTIRUN_FLAGS for a in args) or any(a.startswith(f"{DIR_KEY}=") for a in args):
        return args, None
    overrides = task_overrides(args)
    if any(o.replace(" ", "").lower() == "rerun=true" for o in overrides):
        return args, None
    found = unfinished(launch_dir, overrides)
    return ([*args, f"{DIR_KEY}={found.as_posix()}"], found) if found is not None else (args, None)
