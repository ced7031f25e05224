"""The tests' fork server (tests/forked_cli.py) gives what a fresh ``python -m hx.cli`` gives."""
from __future__ import annotations

import os
import subprocess
import sys

from forked_cli import _get_server, run_cli


def _env(**extra: str) -> dict[str, str]:
    return {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", **extra}


def _fresh(args: list[str], cwd, env) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hx.cli", *args], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=300)


def test_a_refusal_and_the_help_read_the_same_forked_as_fresh(tmp_path):
    assert _get_server() is not None  # the server serves this environment
    for args in (["env=chian"], ["seed=abc", "scale=smoke"], ["--help"]):
        forked, fresh = run_cli(args, tmp_path, _env()), _fresh(args, tmp_path, _env())
        assert (forked.returncode, forked.stdout, forked.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr)
    assert run_cli(["env=chian"], tmp_path, _env()).returncode == 2


def test_another_pythonpath_gets_a_fresh_interpreter(tmp_path):
    (tmp_path / "sitecustomize.py").write_text("import sys\nprint('fresh interpreter', file=sys.stderr)\n")
    env = _env(PYTHONPATH=f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
    assert "fresh interpreter" in run_cli(["env=chian"], tmp_path, env).stderr


def test_a_started_run_can_be_signalled_and_a_forgotten_one_does_not_block_the_next(tmp_path):
    """start_cli: a run forked off the server that the test signals as it would a Popen; one left
    running (a test that failed before waiting) is killed when the next command needs the server."""
    import signal

    from forked_cli import ForkedProcess, start_cli

    args = ["env=chain", "scale=smoke", "experiment.episodes=200", "experiment.stop_when_complete=false",
            f"hydra.run.dir={tmp_path / 'run'}", f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}"]
    proc = start_cli(args, tmp_path, _env())
    assert isinstance(proc, ForkedProcess) and proc.poll() is None
    proc.send_signal(signal.SIGKILL)
    assert proc.wait(timeout=60) == -signal.SIGKILL and proc.poll() == -signal.SIGKILL
    forgotten = start_cli(args, tmp_path, _env())
    assert run_cli(["env=chian"], tmp_path, _env()).returncode == 2  # served at once, the other killed
    try:
        os.kill(forgotten.pid, 0)
    except ProcessLookupError:
        pass
    else:
        raise AssertionError("the forgotten run is still running")


def test_a_variable_read_at_mujocos_import_leaves_the_server_serving(tmp_path, monkeypatch):
    """hx's video code sets MUJOCO_GL in the process that records, a test's worker included: the server,
    which never imports mujoco or PyOpenGL, still serves, and its child reads the value as a fresh one."""
    from forked_cli import _server_for, run_module

    assert _get_server() is not None
    monkeypatch.setenv("MUJOCO_GL", "egl-from-the-test")
    env = _env()
    assert _server_for(env) is not None
    (tmp_path / "show_gl.py").write_text(
        "import os, sys\nprint(os.environ['MUJOCO_GL'], [m for m in ('mujoco', 'OpenGL') if m in sys.modules])\n")
    proc = run_module("show_gl", [], tmp_path, env)
    assert (proc.returncode, proc.stdout.strip()) == (0, "egl-from-the-test []"), proc.stderr


def test_the_light_server_reports_the_modules_a_fresh_interpreter_loaded(tmp_path, monkeypatch):
    """run_module(preload="light", report=...): the heavy modules loaded when a refusal or the help page
    ended, the same forked off the light server as from a new interpreter (HX_TEST_FORK=0)."""
    from forked_cli import _get_server, run_module

    heavy = ["torch", "mlflow", "mlflow.store.tracking.sqlalchemy_store", "matplotlib", "stable_baselines3", "hydra"]
    assert _get_server("light") is not None
    for args in (["--help"], ["seed=abc", "scale=smoke"]):
        forked = run_module("hx.cli", args, tmp_path, _env(), preload="light", report=heavy)
        with monkeypatch.context() as fresh_only:
            fresh_only.setenv("HX_TEST_FORK", "0")
            fresh = run_module("hx.cli", args, tmp_path, _env(), preload="light", report=heavy)
        assert (forked.returncode, forked.stdout, forked.loaded) == (fresh.returncode, fresh.stdout, fresh.loaded)
        assert forked.loaded == ["hydra"]  # the server's own imports count: hydra is what every command loads
