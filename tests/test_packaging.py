"""Packaging: a plain (non-editable) install must ship the config tree, or hx-run cannot find its
primary config; the base install (no extras) runs the chain without MuJoCo (and, the same run asked
for tests/test_startup.py, without torch._dynamo)."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from store_template import seed_store

REPO = Path(__file__).resolve().parents[1]


def test_wheel_contains_the_config_tree(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(tmp_path), str(REPO)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (wheel,) = tmp_path.glob("hx-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {f"hx/conf/{p.relative_to(REPO / 'conf').as_posix()}" for p in (REPO / "conf").rglob("*.yaml")}
    assert "hx/conf/config.yaml" in expected
    assert expected <= names
    assert "hx/cli/main.py" in names


# ------------------------------------------------------------ the base install, without MuJoCo
# `pip install hx` has no mujoco and no gymnasium-robotics (extras hx[mujoco], hx[robotics]). A
# sitecustomize on PYTHONPATH makes both unimportable in the subprocess, as if not installed, and
# logs every attempt to import them (make check-install does the same check in a real fresh venv).
# At the interpreter's exit (after every other exit handler) it also writes which of LOOKED_FOR were
# loaded.
LOOKED_FOR = ("torch", "torch._dynamo")
BLOCKER = f'''
import atexit, os, sys

class _NotInstalled:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("mujoco", "gymnasium_robotics"):
            with open(os.environ["HX_BLOCKED_LOG"], "a") as log:
                log.write(name + "\\n")
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None

def _say_what_was_loaded():
    with open(os.environ["HX_LOADED_LOG"], "w") as log:
        log.write("\\n".join(m for m in {LOOKED_FOR!r} if m in sys.modules))

sys.meta_path.insert(0, _NotInstalled())
atexit.register(_say_what_was_loaded)
'''


def _hx_run_without_mujoco(tmp_path, *overrides):
    """hx-run with ``overrides`` in a new interpreter that cannot import MuJoCo or gymnasium-robotics:
    the process, the imports of them it tried, and which of LOOKED_FOR it had loaded when it exited."""
    (tmp_path / "block").mkdir()
    (tmp_path / "block" / "sitecustomize.py").write_text(BLOCKER)
    log, loaded = tmp_path / "blocked.log", tmp_path / "loaded.log"
    log.touch()
    loaded.touch()
    path = os.pathsep.join(p for p in (str(tmp_path / "block"), os.environ.get("PYTHONPATH")) if p)
    env = {**os.environ, "PYTHONPATH": path, "HX_BLOCKED_LOG": str(log), "HX_LOADED_LOG": str(loaded),
           "MLFLOW_TRACKING_URI": "", "OMP_NUM_THREADS": "1"}
    args = [sys.executable, "-m", "hx.cli", f"hydra.run.dir={tmp_path / 'run'}",
            f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}", *overrides]
    proc = subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    return proc, log.read_text().split(), loaded.read_text().split()


@pytest.mark.parametrize("env, hint", [
    ("halfcheetah", "env=halfcheetah needs mujoco: pip install 'hx[mujoco]'"),
    ("hand_block", "env=hand_block needs gymnasium-robotics: pip install 'hx[robotics]'"),
])
def test_env_without_its_optional_package_stops_at_start_up_with_the_hint(tmp_path, env, hint):
    proc, _, _ = _hx_run_without_mujoco(tmp_path, f"env={env}", "method=ours", "scale=smoke")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert hint in proc.stderr.splitlines(), proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "mlflow.db").exists()  # stopped before any run was opened


def test_chain_runs_without_mujoco_and_never_imports_it(tmp_path):
    """One fresh chain job answers two questions: the base install runs it without MuJoCo, and a run
    that never compiles does not import torch._dynamo (tests/test_startup.py asks the same of Acrobot).
    The job is small (one episode of a 5-state chain, 2 minibatch steps per env step): every step still
    fits the generator with hx's optimizer, the part that could import torch._dynamo."""
    seed_store(tmp_path / "mlflow.db", cwd=tmp_path)  # what MLflow makes of a new store is not the question
    proc, attempts, loaded = _hx_run_without_mujoco(tmp_path, "env=chain", "method=ours", "scale=smoke",
                                                    "experiment.episodes=1", "env.n_states=5", "model.fit.steps=2")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "ours on chain" in proc.stdout + proc.stderr and "[hx] done in" in proc.stdout + proc.stderr
    assert attempts == []  # not even tried: no `try: import mujoco` on the chain's path
    assert "torch" in loaded and "torch._dynamo" not in loaded, loaded


def test_optional_packages_are_extras_not_core_dependencies():
    import tomllib

    from hx.envs import OPTIONAL

    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    core = " ".join(project["dependencies"])
    extras = project["optional-dependencies"]
    for _package, (dist, extra) in OPTIONAL.items():
        assert dist not in core, f"{dist} is a core dependency; the base install must run the chain without it"
        assert any(req.startswith(dist) for req in extras[extra]), (extra, dist)
    assert any(req.startswith("mujoco") for req in extras["robotics"])  # hx[robotics] alone is enough
