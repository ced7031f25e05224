"""What a command of hx's loaded before it exited, asked of many commands without a new interpreter each.

tests/test_startup.py asks, of a refusal or a help page, which heavy modules (torch, MLflow's store,
Stable-Baselines3, matplotlib) were imported by the time it exited. A new interpreter per command spent
about a third of its CPU importing Hydra, OmegaConf, NumPy and Gymnasium, which every command imports
and none of which is heavy. :class:`ProbeServer` is one interpreter that imported those third-party
libraries only (no hx module, and none of the heavy ones: it checks) and forks one child per command:
the child imports hx's entry point, runs its ``main`` with the command's arguments in the command's
directory, and reports its exit status, its output and the heavy modules in ``sys.modules`` at its
end - anything the server had imported included, so a child never hides what its own imports brought.
Unlike tests/forked_cli.py's server, this one has imported none of the heavy libraries it looks for.
Where there is no ``fork``, or ``HX_TEST_FORK=0`` turns the servers off, each command gets a new
interpreter that asks the same.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

_SERVER = r"""
import importlib, json, os, pkgutil, sys, traceback
# What every hx-run command imports before it refuses or helps, third-party and light.
import numpy, gymnasium, yaml, omegaconf, hydra, hydra.utils, hydra.compose, hydra.core.plugins
import hydra._internal.hydra, hydra._internal.config_loader_impl, hydra._internal.instantiate._instantiate2
# The launchers Hydra's plugin scan imports (installed packages only: hx's own plugins stay the child's).
import hydra_plugins
site = [p for p in hydra_plugins.__path__ if "site-packages" in p]
for info in pkgutil.walk_packages(site, prefix="hydra_plugins."):
    try:
        importlib.import_module(info.name)
    except Exception:  # Hydra's scan skips a plugin that fails to import, and so does the child's
        pass
heavy = json.loads(sys.argv[1])
early = sorted(m for m in heavy if m in sys.modules) + sorted(m for m in sys.modules if m.split(".")[0] == "hx")
if early:
    sys.exit(f"the probe server imported {early}")
print("ready", flush=True)


def child(request):
    os.chdir(request["cwd"])
    os.dup2(os.open(os.devnull, os.O_RDONLY), 0)  # the protocol's pipe is the server's alone
    for fd, path in ((1, request["stdout"]), (2, request["stderr"])):
        target = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(target, fd)
        os.close(target)
    sys.argv = [request["prog"], *request["args"]]
    try:
        code = importlib.import_module(request["module"]).main()
    except SystemExit as stop:
        code = stop.code
    except BaseException:
        traceback.print_exc()
        code = "raised"
    sys.stdout.flush()
    sys.stderr.flush()
    loaded = [m for m in heavy if m in sys.modules]
    with open(request["result"], "w") as out:
        json.dump({"code": code if code is None or isinstance(code, int) else str(code), "loaded": loaded}, out)
    os._exit(0)


for line in sys.stdin:
    request = json.loads(line)
    pid = os.fork()
    if pid == 0:
        child(request)
    _, status = os.waitpid(pid, 0)
    print(json.dumps({"status": os.waitstatus_to_exitcode(status)}), flush=True)
"""


# A new interpreter's answer to the same question (no fork server): the result as the last line of stderr.
_FRESH = r"""
import importlib, json, sys
module, heavy = sys.argv[3], json.loads(sys.argv[4])
sys.argv = [sys.argv[1], *json.loads(sys.argv[2])]
try:
    code = importlib.import_module(module).main()
except SystemExit as stop:
    code = stop.code
print(json.dumps({"code": code if code is None or isinstance(code, int) else str(code),
                  "loaded": [m for m in heavy if m in sys.modules]}), file=sys.stderr)
"""


class ProbeServer:
    """The forking interpreter; :meth:`probe` asks it one command. The environment of every command is
    the one it was started with."""

    def __init__(self, heavy: tuple[str, ...], env: dict[str, str]) -> None:
        self.heavy, self.env = heavy, env
        self.proc: subprocess.Popen | None = None
        if os.environ.get("HX_TEST_FORK", "1") == "0" or not hasattr(os, "fork"):
            return
        self.proc = subprocess.Popen([sys.executable, "-c", _SERVER, json.dumps(list(heavy))], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        ready = self.proc.stdout.readline().strip()
        if ready != "ready":
            raise RuntimeError(f"the probe server did not start (exit status {self.proc.wait()})")

    def probe(self, cwd: Path, args: list[str], prog: str, module: str) -> tuple[object, list[str], str, str]:
        """(exit status, the heavy modules loaded when it exited, stdout, stderr) of ``prog args``
        (``module``'s ``main``) run in ``cwd``."""
        if self.proc is None:
            return self._fresh(cwd, args, prog, module)
        with tempfile.TemporaryDirectory(prefix="hx-probe-") as tmp:
            files = {name: str(Path(tmp, name)) for name in ("stdout", "stderr", "result")}
            request = {"cwd": str(cwd), "args": list(args), "prog": prog, "module": module, **files}
            self.proc.stdin.write(json.dumps(request) + "\n")
            self.proc.stdin.flush()
            reply = self.proc.stdout.readline()
            if not reply:
                raise RuntimeError(f"the probe server ended (exit status {self.proc.wait()})")
            status = json.loads(reply)["status"]
            said = Path(files["stdout"]).read_text(), Path(files["stderr"]).read_text()
            if status != 0 or not Path(files["result"]).exists():
                raise AssertionError(f"the probe of {prog} {args} ended with {status}:\n{said[0]}\n{said[1]}")
            found = json.loads(Path(files["result"]).read_text())
        return found["code"], found["loaded"], said[0], said[1]

    def _fresh(self, cwd: Path, args: list[str], prog: str, module: str) -> tuple[object, list[str], str, str]:
        proc = subprocess.run([sys.executable, "-c", _FRESH, prog, json.dumps(list(args)), module,
                               json.dumps(list(self.heavy))], cwd=cwd, env=self.env, capture_output=True, text=True,
                              timeout=600)
        *said, last = proc.stderr.rstrip("\n").splitlines()
        found = json.loads(last)
        return found["code"], found["loaded"], proc.stdout, "\n".join(said)

    def close(self) -> None:
        if self.proc is None:
            return
        self.proc.stdin.close()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self.proc.stdout.close()


def server_env() -> dict[str, str]:
    """The probes' environment: this one, with no MLflow store named by the environment."""
    return {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1"}


__all__ = ["ProbeServer", "server_env"]
