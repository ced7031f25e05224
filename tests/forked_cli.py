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

A second kind of server (``preload="light"``) imported only what every command imports before it
refuses or prints its help - NumPy, Gymnasium, Hydra and the launchers its plugin scan finds, none
of the heavy libraries and no hx module (it checks) - for the tests that ask which heavy modules a
command loaded: ``report=`` names the modules whose presence in ``sys.modules`` the child reports
when it ends (:attr:`Finished.loaded`; a fresh interpreter reports the same where there is no server).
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
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

# Read once at interpreter start or at torch's import: a child with other values must be a new process.
# MUJOCO_GL and PYOPENGL_PLATFORM are read when mujoco and PyOpenGL are imported, which the server never
# does (it checks), so a child reads them as a fresh process would; hx's video code sets MUJOCO_GL in the
# process that records, a test's worker included, and that must not turn the server off for the rest of it.
_START_UP_VARIABLES = ("PYTHONPATH", "OMP_NUM_THREADS", "MKL_NUM_THREADS", "PYTHONHASHSEED", "PYTHONSAFEPATH")


@dataclass(frozen=True)
class Preload:
    """What a kind of server imports before it forks (third-party only), whether it imports the
    launchers Hydra's plugin scan finds too, and the modules it must not have imported (a name, or
    a top-level package for all of its modules)."""

    imports: tuple[str, ...]
    plugins: bool
    never: tuple[str, ...]


PRELOADS = {
    # What an hx-run job imports before it logs anything (not torch._dynamo, which a run that never
    # compiles does not import either), and the figures every run logs (hx.experiments.plots): pyplot's
    # import chooses no backend, the child's matplotlib.use("Agg") or MPLBACKEND still decides it.
    "job": Preload(("numpy", "torch", "torch.optim", "gymnasium", "stable_baselines3", "hydra", "omegaconf", "mlflow",
                    "mlflow.store.tracking.sqlalchemy_store", "alembic", "sqlalchemy", "matplotlib",
                    "matplotlib.pyplot", "matplotlib.colors"), plugins=False, never=("mujoco", "OpenGL")),
    # What every hx-run command imports before it refuses or helps, light, for the start-up tests.
    "light": Preload(("numpy", "gymnasium", "yaml", "omegaconf", "hydra", "hydra.utils", "hydra.compose",
                      "hydra.core.plugins", "hydra._internal.hydra", "hydra._internal.config_loader_impl",
                      "hydra._internal.instantiate._instantiate2"), plugins=True,
                     never=("torch", "mlflow", "sqlalchemy", "matplotlib", "stable_baselines3", "hx")),
}

_SERVER = r"""
import importlib, json, os, pkgutil, runpy, signal, sys, traceback
preload = json.loads(sys.argv[3])
for name in preload["imports"]:
    importlib.import_module(name)
if preload["plugins"]:  # installed launchers only: hx's own plugins stay the child's to import
    import hydra_plugins
    for info in pkgutil.walk_packages([p for p in hydra_plugins.__path__ if "site-packages" in p],
                                      prefix="hydra_plugins."):
        try:
            importlib.import_module(info.name)
        except Exception:  # Hydra's scan skips a plugin that fails to import, and so does the child's
            pass
_early = sorted(m for m in sys.modules if m in preload["never"] or m.split(".")[0] in preload["never"])
if _early:
    sys.exit(f"the fork server imported {_early}, which it must leave to the child")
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
        if request["report"] is not None:
            with open(request["result"], "w") as out:
                json.dump([m for m in request["report"] if m in sys.modules], out)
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
    """One server of each kind per test process (each xdist worker has its own), started at its first use."""

    def __init__(self, preload: Preload) -> None:
        self.env = {k: os.environ.get(k) for k in _START_UP_VARIABLES}
        self.running: int | None = None  # the pid of the child whose end the server has not yet replied
        to_server_r, to_server_w = os.pipe()
        from_server_r, from_server_w = os.pipe()
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVER, str(to_server_r), str(from_server_w),
                                      json.dumps(asdict(preload))],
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

    def start(self, module: str, args: list[str], cwd: Path, env: dict[str, str], out: Path, err: Path,
              report: Sequence[str] | None = None, result: Path | None = None) -> int:
        """Fork a child that runs ``module`` with ``args``, its output into ``out`` and ``err`` (and
        the ``report`` modules it has loaded at its end into ``result``); its pid. The server serves
        nothing else until :meth:`returncode` has read the child's end: a child still running then (a
        test that failed before it waited for its run) is killed first."""
        if self.running is not None:
            os.kill(self.running, signal.SIGKILL)
            self.returncode(60)
        request = {"module": module, "args": args, "cwd": str(cwd), "env": env, "stdout": str(out), "stderr": str(err),
                   "report": None if report is None else list(report), "result": str(result)}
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

    def run(self, module: str, args: list[str], cwd: Path, env: dict[str, str], timeout: float,
            report: Sequence[str] | None) -> tuple[int, str, str, list[str] | None]:
        with tempfile.TemporaryDirectory(prefix="hx-fork-") as tmp:
            out, err, result = Path(tmp, "stdout"), Path(tmp, "stderr"), Path(tmp, "loaded")
            pid = self.start(module, args, cwd, env, out, err, report, result)
            started = time.monotonic()
            code = self.returncode(timeout)
            if code is None:  # as subprocess.run: kill it, then say it timed out
                os.kill(pid, signal.SIGKILL)
                self.returncode(60)
                raise subprocess.TimeoutExpired([module, *args], timeout, out.read_text(), err.read_text())
            assert time.monotonic() - started <= timeout + 1
            loaded = json.loads(result.read_text()) if report is not None else None
            return code, out.read_text(), err.read_text(), loaded

    def close(self) -> None:
        self.requests.close()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


_servers: dict[str, _Server] = {}


def _get_server(preload: str = "job") -> _Server | None:
    """The running server of kind ``preload`` (:data:`PRELOADS`), started if need be; None: no fork."""
    if os.environ.get("HX_TEST_FORK", "1") == "0" or not hasattr(os, "fork"):
        return None
    server = _servers.get(preload)
    if server is None or server.proc.poll() is not None:
        server = _servers[preload] = _Server(PRELOADS[preload])
        atexit.register(server.close)
    return server


def _server_for(env: dict[str, str], preload: str = "job") -> _Server | None:
    """The fork server, where it can serve a child with the environment ``env``; None: a real process."""
    server = _get_server(preload)
    return server if server is not None and server.serves(env) else None


class Finished(subprocess.CompletedProcess):
    """What ``subprocess.run`` returns, and ``loaded``: the modules of ``report`` that the command had
    loaded when it ended (None when none were asked for)."""

    def __init__(self, args: list[str], returncode: int, stdout: str, stderr: str, loaded: list[str] | None) -> None:
        super().__init__(args, returncode, stdout, stderr)
        self.loaded = loaded


# A new interpreter's ``python -m module`` that reports, as a forked child does, the modules it loaded.
_FRESH_REPORT = r"""
import json, runpy, sys
module, report, result = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
sys.argv = [sys.executable, *json.loads(sys.argv[4])]
try:
    runpy.run_module(module, run_name="__main__", alter_sys=True)
finally:
    with open(result, "w") as out:
        json.dump([m for m in report if m in sys.modules], out)
"""


def _fresh(command: list[str], cwd: str | os.PathLike, env: dict[str, str], timeout: float,
           report: Sequence[str] | None) -> Finished:
    """``command`` (``python -m module *args``) in a new interpreter; with ``report``, run by a script
    that reports the modules it loaded."""
    module, args = command[2], command[3:]
    if report is None:
        proc = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
        return Finished(command, proc.returncode, proc.stdout, proc.stderr, None)
    with tempfile.TemporaryDirectory(prefix="hx-fresh-") as tmp:
        result = Path(tmp, "loaded")
        script = [sys.executable, "-c", _FRESH_REPORT, module, json.dumps(list(report)), str(result), json.dumps(args)]
        proc = subprocess.run(script, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
        return Finished(command, proc.returncode, proc.stdout, proc.stderr, json.loads(result.read_text()))


def run_module(module: str, args: list[str], cwd: str | os.PathLike, env: dict[str, str] | None = None,
               timeout: float = 600, *, preload: str = "job", report: Sequence[str] | None = None) -> Finished:
    """What ``subprocess.run([python, "-m", module, *args], cwd=cwd, env=env, capture_output=True,
    text=True, timeout=timeout)`` returns, from a child forked off the server of kind ``preload``
    where the environment allows one; ``report``: the modules whose loading it reports (module docstring)."""
    env = dict(os.environ if env is None else env)
    server, command = _server_for(env, preload), [sys.executable, "-m", module, *args]
    if server is None:
        return _fresh(command, cwd, env, timeout, report)
    code, out, err, loaded = server.run(module, list(args), Path(cwd), env, timeout, report)
    return Finished(command, code, out, err, loaded)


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
