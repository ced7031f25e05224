"""A study job's process, and the signals that stop a runner: each is passed on to the running jobs,
which save a checkpoint at their next episode end and exit (a second Ctrl-C stops them at once)."""
from __future__ import annotations

import signal
import subprocess
from pathlib import Path

from hx.core import code_version
from hx.study.ledger import open_ledger
from hx.study.snapshot import hx_run_command
from hx.study.state import store_uri
from hx.study.study_file import JobSpec

#: Signals that stop a runner; SIGHUP is passed on to the jobs as SIGTERM.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def start(job: JobSpec, work: Path, code: Path | None = None) -> subprocess.Popen:
    """Start the job's hx-run in ``<work>/<job>`` (its output directory, its working directory), logging
    to ``<work>/<job>.log``, its pid in ``<work>/<job>.pid``; with ``code``, importing hx from there."""
    run_dir = work / job.name
    run_dir.mkdir(parents=True, exist_ok=True)
    open_ledger(job, work)
    command = [*hx_run_command(), *job.overrides, f"hydra.run.dir={run_dir}", f"tracking.uri={store_uri(work)}"]
    env = code_version.job_env(code)  # with code: the snapshot's hx before any other
    log = open(work / f"{job.name}.log", "a")  # closed with the process
    # its own session: a Ctrl-C at the terminal reaches the job only through the runner, once; its working
    # directory is its output directory, so that the runner's (a checkout) never shadows PYTHONPATH
    proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                            cwd=run_dir)
    (work / f"{job.name}.pid").write_text(str(proc.pid))
    return proc


class StudyStopped(Exception):
    """A runner stopped by a signal after its running jobs saved and exited; ``signum`` is the signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class Stops:
    """While installed: a stop signal is recorded and passed on to every running job."""

    def __init__(self, running: dict) -> None:
        self.running = running
        self.received: list[int] = []
        self._previous: dict = {}

    def _on_signal(self, signum, frame) -> None:
        self.received.append(signum)
        forwarded = signal.SIGTERM if signum == signal.SIGHUP else signum
        for proc, _ in self.running.values():
            if proc.poll() is None:
                proc.send_signal(forwarded)

    def __enter__(self) -> Stops:
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._on_signal) for sig in STOP_SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
