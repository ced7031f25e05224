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
