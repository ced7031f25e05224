"""``hx-run`` for the tests without paying its imports each time: a fork server.

A test that runs ``python -m hx.cli ...`` spends most of its seconds importing torch, MLflow, Hydra and
Stable-Baselines3 before the job starts. :func:`run_cli` gives the same result, a
``subprocess.CompletedProcess`` with the exit status, stdout and stderr of a fresh process, from a child
forked off a server process that imported those libraries once. Each job still runs in a process of its
own: its globals, signal handlers, working directory and environment are its own, and a crash or an
``os._exit`` ends only that child. The server imports third-party libraries only (no hx module, whose
import-time state a test may be about) and runs nothing, so a child starts from the state a fresh
interpreter reaches after those imports.

What a fork cannot give, :func:`run_cli` leaves to a real subprocess: an environment whose
``PYTHONPATH`` or thread variables differ from the server's (both are read when the interpreter starts
or torch is imported), and a platform without ``fork``. ``HX_TEST_FORK=0`` turns the server off.
"""
from __future__ import annotations

import atexit
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# Read once at interpreter start or at torch's import: a child with other values must be a new process.
# MUJOCO_GL and PYOPENGL_PLATFORM are read when mujoco and PyOpenGL are imported, which the server never
# does (it checks), so a child reads them as a fresh process would; hx's video code sets MUJOCO_GL in the
# process that records, a test's worker included, and that must not turn the server off for the rest of it.
_START_UP_VARIABLES = ("PYTHONPATH", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "PYTHONHASHSEED", "PYTHONSAFEPATH")
_NEVER_IMPORTED = ("mujoco", "OpenGL")

_SERVER = r"""
import json, os, runpy, signal, sys, traceback
# What an hx-run job imports before it logs anything (third-party only; not torch._dynamo, which a
# run that never compiles does not import either).
import numpy, torch, torch.optim, gymnasium, stable_baselines3, hydra, omegaconf, mlflow
import mlflow.store.tracking.sqlalchemy_store, alembic, sqlalchemy
# The figures every run logs (hx.experiments.plots). pyplot's import chooses no backend: the child's
# matplotlib.use("Agg"), or its MPLBACKEND, still decides it, as in a fresh interpreter.
import matplotlib, matplotlib.pyplot, matplotlib.colors
# What reads MUJOCO_GL or PYOPENGL_PLATFORM at its import stays for the child to import (see above).
_early = sorted(m for m in sys.modules if m.split(".")[0] in sys.argv[3].split(","))
if _early:
    sys.exit(f"the fork server imported {_early}, which read their environment at import")
protocol_in, protocol_out = os.fdopen(int(sys.argv[1]), "r"), os.fdopen(int(sys.argv[2]), "w")
protocol_out.write("ready\n"); protocol_out.flush()


def child(request):
    os.chdir(request["cwd"])
    os.environ.clear()
    os.environ.update(request["env"])
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    for fd, path in ((1, request["stdout"]), (2, request["stderr"])):
        target = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(target, fd)
        os.close(target)
    sys.stdout.reconfigure(line_buffering=True)
    sys.stderr.reconfigure(line_buffering=True)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    sys.argv = [sys.executable, *request["args"]]  # run_module puts the module's file first
    code = 0
    try:
        runpy.run_module(request["module"], run_name="__main__", alter_sys=True)
    except SystemExit as stop:
        if stop.code is None:
            code = 0
        elif isinstance(stop.code, int):
            code = stop.code
        else:
            print(stop.code, file=sys.stderr)
            code = 1
    except BaseException:
        traceback.print_exc()
        code = 1
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    finally:
        os._exit(code & 0xFF)


for line in protocol_in:
    request = json.loads(line)
    pid = os.fork()
    if pid == 0:
        protocol_in.close(); protocol_out.close()
        child(request)
    protocol_out.write(json.dumps({"pid": pid}) + "\n"); protocol_out.flush()
    _, status = os.waitpid(pid, 0)
    protocol_out.write(json.dumps({"returncode": os.waitstatus_to_exitcode(status)}) + "\n"); protocol_out.flush()
"""


class _Server:
    """One server per test process (each xdist worker has its own), started at the first use."""

    def __init__(self) -> None:
        self.env = {k: os.environ.get(k) for k in _START_UP_VARIABLES}
        self.running: int | None = None  # the pid of the child whose end the server has not yet replied
        to_server_r, to_server_w = os.pipe()
        from_server_r, from_server_w = os.pipe()
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVER, str(to_server_r), str(from_server_w),
                                      ",".join(_NEVER_IMPORTED)],
                                     pass_fds=(to_server_r, from_server_w), stdin=subprocess.DEVNULL)
        os.close(to_server_r)
        os.close(from_server_w)
        self.requests = os.fdopen(to_server_w, "w")
        self.replies = os.fdopen(from_server_r, "r")
        if self._reply(300) != "ready":
            raise RuntimeError("the hx-run fork server did not start")

    def _reply(self, timeout: float | None) -> str | None:
        ready, _, _ = select.select([self.replies], [], [], timeout)
        if not ready:
            return None
        line = self.replies.readline()
        if not line:
            raise RuntimeError(f"the hx-run fork server ended (exit status {self.proc.poll()})")
        return line.strip()

    def serves(self, env: dict[str, str]) -> bool:
        return self.proc.poll() is None and all(env.get(k) == v for k, v in self.env.items())

    def start(self, module: str, args: list[str], cwd: Path, env: dict[str, str], out: Path, err: Path) -> int:
        """Fork a child that runs ``module`` with ``args``, its output into ``out`` and ``err``; its pid.
        The server serves nothing else until :meth:`returncode` has read the child's end: a child still
        running then (a test that failed before it waited for its run) is killed first."""
        if self.running is not None:
            os.kill(self.running, signal.SIGKILL)
            self.returncode(60)
        request = {"module": module, "args": args, "cwd": str(cwd), "env": env, "stdout": str(out), "stderr": str(err)}
        self.requests.write(json.dumps(request) + "\n")
        self.requests.flush()
        self.running = json.loads(self._reply(60) or "{}")["pid"]
        return self.running

    def returncode(self, timeout: float | None) -> int | None:
        """The started child's exit status (negative: the signal that ended it), or None if it has not
        ended within ``timeout`` seconds."""
        reply = self._reply(timeout)
        if reply is None:
            return None
        self.running = None
        return json.loads(reply)["returncode"]

    def run(self, module: str, args: list[str], cwd: Path, env: dict[str, str], timeout: float) -> tuple[int, str, str]:
        with tempfile.TemporaryDirectory(prefix="hx-fork-") as tmp:
            out, err = Path(tmp, "stdout"), Path(tmp, "stderr")
            pid = self.start(module, args, cwd, env, out, err)
            started = time.monotonic()
            code = self.returncode(timeout)
            if code is None:  # as subprocess.run: kill it, then say it timed out
                os.kill(pid, signal.SIGKILL)
                self.returncode(60)
                raise subprocess.TimeoutExpired([module, *args], timeout, out.read_text(), err.read_text())
            assert time.monotonic() - started <= timeout + 1
            return code, out.read_text(), err.read_text()

    def close(self) -> None:
        self.requests.close()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


_server: _Server | None = None


def _get_server() -> _Server | None:
    global _server
    if os.environ.get("HX_TEST_FORK", "1") == "0" or not hasattr(os, "fork"):
        return None
    if _server is None or _server.proc.poll() is not None:
        _server = _Server()
        atexit.register(_server.close)
    return _server


def _server_for(env: dict[str, str]) -> _Server | None:
    """The fork server, where it can serve a child with the environment ``env``; None: a real process."""
    server = _get_server()
    return server if server is not None and server.serves(env) else None


def run_module(module: str, args: list[str], cwd: str | os.PathLike, env: dict[str, str] | None = None,
               timeout: float = 600) -> subprocess.CompletedProcess:
    """What ``subprocess.run([python, "-m", module, *args], cwd=cwd, env=env, capture_output=True,
    text=True, timeout=timeout)`` returns, from a forked child where the environment allows one."""
    env = dict(os.environ if env is None else env)
    server = _server_for(env)
    command = [sys.executable, "-m", module, *args]
    if server is None:
        return subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    code, out, err = server.run(module, list(args), Path(cwd), env, timeout)
    return subprocess.CompletedProcess(command, code, out, err)


def run_cli(args: list[str], cwd: str | os.PathLike, env: dict[str, str] | None = None,
            timeout: float = 600) -> subprocess.CompletedProcess:
    """``hx-run *args`` (``python -m hx.cli``): :func:`run_module` of the CLI."""
    return run_module("hx.cli", args, cwd, env, timeout)


class ForkedProcess:
    """A started ``hx-run``, forked off the server: what the tests use of a ``subprocess.Popen``
    (``pid``, ``poll``, ``wait``, ``send_signal``, ``kill``, ``communicate``, ``returncode``; the
    output is read once it has ended). Until it ends, the server runs nothing else."""

    def __init__(self, server: _Server, args: list[str], cwd: Path, env: dict[str, str]) -> None:
        self._server = server
        self._tmp = tempfile.TemporaryDirectory(prefix="hx-fork-")
        self._out, self._err = Path(self._tmp.name, "stdout"), Path(self._tmp.name, "stderr")
        self.args = [sys.executable, "-m", "hx.cli", *args]
        self.pid = server.start("hx.cli", list(args), cwd, env, self._out, self._err)
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            self.returncode = self._server.returncode(0)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            self.returncode = self._server.returncode(timeout)
            if self.returncode is None:
                raise subprocess.TimeoutExpired(self.args, timeout or 0)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.returncode is None:
            os.kill(self.pid, sig)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def communicate(self, timeout: float | None = None) -> tuple[str, str]:
        self.wait(timeout)
        return self._out.read_text(), self._err.read_text()


def start_cli(args: list[str], cwd: str | os.PathLike, env: dict[str, str] | None = None):
    """``hx-run *args`` started, not waited for: a :class:`ForkedProcess` where the environment allows a
    fork (see :func:`run_module`), else a ``subprocess.Popen`` with stdout and stderr piped."""
    env = dict(os.environ if env is None else env)
    server = _server_for(env)
    if server is None:
        return subprocess.Popen([sys.executable, "-m", "hx.cli", *args], cwd=cwd, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
    return ForkedProcess(server, list(args), Path(cwd), env)
