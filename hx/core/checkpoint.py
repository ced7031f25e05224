"""Checkpoints: what a run needs to continue exactly after a kill, written atomically, read safely.

A checkpoint is one ``torch.save`` of a nested dict of tensors, numbers, strings, lists, tuples and
dicts (numpy arrays become tensors on the way, :mod:`hx.core.safe_values`), so it loads with
``torch.load(weights_only=True)``: nothing in it can run code. Each is written to a temporary file
in the same directory and renamed into place, so a file named ``step-<n>.pt`` is always whole;
the newest ``keep`` stay. At resume the newest that loads is used; one that does not load is
reported (logged, and returned in ``Checkpoints.rejected``) and the one before it is tried.

Loops save at their natural boundaries (the end of an episode) once ``every`` env steps have passed
since the last save, and at once when a SIGTERM or SIGUSR1 (Slurm's and submitit's preemption
signals) or a SIGINT (Ctrl-C) arrived: then they raise :class:`Preempted`, and rerunning the same
command resumes. After a Ctrl-C a loop waits at most ``stop_wait_s`` seconds for that boundary (a
short run may never reach an episode end); past that it stops without saving (:class:`Preempted`
with ``saved=False``) and the rerun continues from the last checkpoint, or from the start. A second
Ctrl-C before that boundary interrupts at once (KeyboardInterrupt).
"""
from __future__ import annotations

import os
import re
import signal
import sys
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

from hx.core.console import get as _get_log
from hx.core.params import Declared, Int, Rule
from hx.core.safe_values import from_safe, to_safe

# numpy, torch and hx.core.rng_state (which imports torch) are imported by the functions that save
# and load: validation reads ``Checkpoints``' rules and ``hx-run`` catches ``Preempted`` without them
# (a refusal prints before torch is imported).

log = _get_log(__name__)

FILE = re.compile(r"^step-(\d+)\.pt$")
STOP_SIGNALS = ("SIGTERM", "SIGUSR1", "SIGINT")  # SIGINT: Ctrl-C
HANDOFF_S = 60  # seconds a submitit job waits for an episode end before it requeues anyway
STOP_WAIT_S = 10  # seconds a Ctrl-C'd loop waits for its next episode end (checkpoint.stop_wait_s)

#: What a loop that hx does not run itself (SB3's ``learn``, driven by a policy) is handed to checkpoint:
#: ``hook(step, state)`` at an episode boundary, with the job's env step and a function returning what
#: to save; the hook saves when due and may then stop the run (the job passes
#: :meth:`Checkpoints.at_boundary`). Whoever calls it knows nothing of runs or signals.
CheckpointHook = Callable[[int, Callable[[], dict]], None]


class Preempted(BaseException):
    """Raised by a loop after a stop signal: after it saved a checkpoint at env step ``step``, or
    (``saved=False``) without one, ``why``; the rerun then continues from env step ``step`` (the
    last checkpoint's; 0: the start)."""

    def __init__(self, signum: int, step: int, saved: bool = True, why: str = "") -> None:
        name = signal.Signals(signum).name
        if saved:
            message = f"stopped by {name} at env step {step}; checkpoint saved"
        else:
            since = f"its last checkpoint (env step {step})" if step else "the start"
            message = f"stopped by {name} without a checkpoint ({why}); a rerun continues from {since}"
        super().__init__(message)
        self.signum, self.step, self.saved = signum, step, saved


def _submitit_role(handler) -> str | None:
    """``"requeue"`` for submitit's checkpoint-and-requeue handler, ``"bypass"`` for the one with
    which it ignores a signal, None for anything else."""
    owner = getattr(handler, "__self__", None)
    if owner is None or not type(owner).__module__.startswith("submitit"):
        return None
    return "requeue" if handler.__name__ == "checkpoint_and_try_requeue" else "bypass"


# ---- the files -------------------------------------------------------------------------------
class Checkpoints(Declared):
    """The checkpoints of one run in ``directory``.

    Args:
        directory: where ``step-<n>.pt`` files go (``<run output dir>/hx/checkpoints``).
        every: env steps between saves (0: only on a stop signal).
        keep: how many of the newest files stay (>= 1).
        stop_wait_s: after a Ctrl-C, the seconds to wait for the loop's next boundary before
            stopping without a checkpoint (None: wait for the boundary however long).
    """

    GROUP = "checkpoint"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"every": Int(0), "keep": Int(1), "stop_wait_s": Int(1, optional=True)}

    def __init__(self, directory: str | os.PathLike, every: int, keep: int = 2,
                 stop_wait_s: int | None = STOP_WAIT_S) -> None:
        self.check_params({"every": every, "keep": keep, "stop_wait_s": stop_wait_s})
        self.directory = Path(directory)
        self.every, self.keep = int(every), int(keep)
        self.stop_wait_s = None if stop_wait_s is None else int(stop_wait_s)
        self.last_saved = 0
        self.header: dict = {}  # saved with every checkpoint: the MLflow run id and the config
        self.stop_signal: int | None = None
        self._handoff = None  # submitit's requeue handler, once its signal arrived
        self._previous: dict = {}  # signal -> the handler before install_signal_handlers
        self.rejected: list[tuple[Path, str]] = []

    # -- signals
    def install_signal_handlers(self) -> None:
        """SIGTERM / SIGUSR1 / SIGINT ask the loop to save and stop at its next boundary (main thread only).

        Under submitit (a Slurm job of ``hydra/launcher=slurm``) its own handlers stay: SIGTERM is
        ignored as submitit ignores it, and its preemption signal (USR2) first lets the loop save at
        its next boundary, then hands over to submitit, which requeues the job (``max_num_timeout``)
        - or does so after ``HANDOFF_S`` seconds if no boundary came (the last periodic checkpoint
        is then the one resumed from)."""
        import threading

        if sys.platform == "win32" or threading.current_thread() is not threading.main_thread():
            return
        for name in (*STOP_SIGNALS, "SIGUSR2", "SIGALRM"):
            sig = getattr(signal, name)
            self._previous.setdefault(sig, signal.getsignal(sig))
        for name in (*STOP_SIGNALS, "SIGUSR2"):
            sig = getattr(signal, name)
            current = signal.getsignal(sig)
            role = _submitit_role(current)
            if role == "requeue":
                self.hand_off_to(sig, current)
            elif role is None and name in STOP_SIGNALS:
                signal.signal(sig, self._on_signal)

    def restore_signal_handlers(self) -> None:
        """Put back the handlers found by :meth:`install_signal_handlers` (the run is over)."""
        if self._previous:
            signal.alarm(0)
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous.clear()

    def hand_off_to(self, sig: int, handler) -> None:
        """On ``sig``: save at the next boundary, then call ``handler(sig, None)`` (which exits)."""
        def on_signal(signum, frame):
            self._on_signal(signum, frame)
            self._handoff = handler
            signal.signal(signal.SIGALRM, lambda *_: self._hand_off())
            signal.alarm(HANDOFF_S)

        signal.signal(sig, on_signal)

    def _hand_off(self) -> None:
        signal.alarm(0)
        handler, self._handoff = self._handoff, None
        if handler is not None:
            handler(self.stop_signal, None)

    def _on_signal(self, signum, frame) -> None:
        if signum == signal.SIGINT and self.stop_signal == signal.SIGINT:  # Ctrl-C twice: stop now
            if self._handoff is None:
                signal.alarm(0)  # the wait is over
            raise KeyboardInterrupt
        first = self.stop_signal is None
        self.stop_signal = signum
        waits = signum == signal.SIGINT and self.stop_wait_s is not None and self._handoff is None
        if waits and first:  # a person waits: stop within stop_wait_s, saved or not
            signal.signal(signal.SIGALRM, self._give_up)
            signal.alarm(int(self.stop_wait_s or 1))
        within = f" (waiting {self.stop_wait_s} s at most: then without one)" if waits else ""
        log.warning(f"[hx] {signal.Signals(signum).name}: saving a checkpoint at the next episode end{within}, then "
                    "stopping; rerun the same command to resume")

    def _give_up(self, signum, frame) -> None:
        """No boundary came within ``stop_wait_s`` of the Ctrl-C: stop here, without a checkpoint."""
        signal.alarm(0)
        raise Preempted(self.stop_signal or signal.SIGINT, self.last_saved, saved=False,
                        why=f"no episode end came within {self.stop_wait_s} s")

    # -- saving
    def due(self, step: int) -> bool:
        """Whether a loop at a boundary at env step ``step`` should save now."""
        if self.stop_signal is not None:
            return True
        return self.every > 0 and step - self.last_saved >= self.every

    def at_boundary(self, step: int, state_fn) -> None:
        """At a loop's boundary (env step ``step``): if due, save the header, the process-wide
        generators and ``state_fn()`` (the loop's objects); after a stop signal, then raise
        :class:`Preempted`."""
        if not self.due(step):
            return
        if self.stop_signal is not None and self._handoff is None and sys.platform != "win32":
            signal.alarm(0)  # the boundary came: no giving up while the checkpoint is written
        from hx.core.rng_state import global_rng_state

        self.save(step, {**self.header, "rng": global_rng_state(), "experiment": state_fn()})
        if self.stop_signal is not None:
            if self._handoff is not None:
                self._hand_off()  # submitit requeues the job and exits
            raise Preempted(self.stop_signal, step)

    def save(self, step: int, state: dict) -> Path:
        """Write ``state`` as ``step-<step>.pt`` atomically, drop all but the newest ``keep``."""
        import torch

        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / f"step-{step}.pt"
        payload = {"step": int(step), "state": to_safe(state)}
        fd, tmp = tempfile.mkstemp(dir=self.directory, prefix=f".step-{step}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as handle:
                torch.save(payload, handle)
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        self.last_saved = int(step)
        for old in self.files()[:-self.keep]:
            old.unlink(missing_ok=True)
        return path

    def save_failed(self, step: int, state: dict) -> Path:
        """The state at a failure (e.g. a diverged fit) as ``failed-step-<n>.pt``, for a post-mortem:
        it is never resumed from (resuming uses the last good ``step-<n>.pt``)."""
        import torch

        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / f"failed-step-{step}.pt"
        tmp = path.with_suffix(".tmp")
        torch.save({"step": int(step), "state": to_safe({**self.header, "experiment": state})}, tmp)
        os.replace(tmp, path)
        return path

    # -- loading
    def files(self) -> list[Path]:
        """The checkpoint files, oldest first."""
        if not self.directory.is_dir():
            return []
        found = [(int(m.group(1)), p) for p in self.directory.iterdir() if (m := FILE.match(p.name))]
        return [p for _, p in sorted(found)]

    def load_latest(self) -> tuple[int, dict] | None:
        """(step, state) of the newest checkpoint that loads, or None when there is none.

        A file that fails to load (truncated, corrupt, not a checkpoint) is reported on stderr,
        recorded in ``rejected``, and the one before it is tried."""
        import torch

        for path in reversed(self.files()):
            try:
                payload = torch.load(path, map_location="cpu", weights_only=True)
                step, state = int(payload["step"]), from_safe(payload["state"])
            except Exception as err:  # any failure to read means "not usable"
                reason = f"{type(err).__name__}: {str(err).splitlines()[0][:200] if str(err) else ''}"
                self.rejected.append((path, reason))
                log.warning(f"[hx] checkpoint {path} is unusable ({reason}); trying the one before it")
                continue
            self.last_saved = step
            return step, state
        return None

    def clear(self) -> None:
        """Remove the checkpoints to resume from (after the run finished); failure states stay."""
        for path in self.files():
            path.unlink(missing_ok=True)


@dataclass
class Resume:
    """What a job starts from: the MLflow run to reopen (or None: a new one), and the checkpoint
    (read by :func:`hx.run.resume.prepare`; an experiment's loop continues from it)."""

    run_id: str | None
    checkpoints: Checkpoints
    step: int | None = None
    state: dict | None = None  # the experiment's part of the checkpoint
    rng: dict | None = None  # the process-wide generators at the checkpoint
    finished: str | None = None  # the id of the run that already finished in this directory: run nothing

    @property
    def resumed(self) -> bool:
        return self.state is not None

    @property
    def saved(self) -> dict:
        """The experiment's part of the checkpoint, of a resumed job (:attr:`resumed`)."""
        if self.state is None:
            raise RuntimeError("not a resumed job: there is no checkpoint state")
        return self.state

    def restore_rng(self) -> None:
        """Set the process-wide generators as they were at the checkpoint: last, after every object
        was rebuilt (building one draws from them)."""
        if self.rng is None:
            raise RuntimeError("not a resumed job: there are no generator states")
        from hx.core.rng_state import set_global_rng_state

        set_global_rng_state(self.rng)
