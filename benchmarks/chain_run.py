"""A whole chain run, timed from outside: ``hx-run env=chain method=disagreement`` for 30 episodes.

The real entry point in a subprocess (start-up, config, MLflow logging and artifacts included) with
``experiment.stop_when_complete=false``, so it runs all ``experiment.episodes`` (30 at paper scale,
49 steps each) instead of stopping at full coverage, into a temporary MLflow store (``--quick``: a
copy of one empty store, :mod:`benchmarks.empty_store`).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from benchmarks.builders import compose_config
from benchmarks.empty_store import copy_empty_store

RUN = ["env=chain", "method=disagreement", "experiment.stop_when_complete=false"]
QUICK = [*RUN, "scale=smoke", "experiment.episodes=1", "env.n_states=10"]
TIMEOUT_S = 300  # a run this slow misses the 3-minute target anyway; bounds make bench on a loaded machine


def timed_hx_run(overrides: list[str], tmp: Path, timeout: float) -> tuple[float, bool]:
    """``hx-run <overrides>`` in a subprocess, its output and MLflow store (``tmp/mlflow.db``) in
    ``tmp``; (wall seconds, whether it was stopped at ``timeout``). A failed run raises."""
    args = [sys.executable, "-m", "hx.cli", *overrides, f"hydra.run.dir={tmp / 'run'}",
            f"tracking.uri=sqlite:///{tmp / 'mlflow.db'}"]
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "TQDM_DISABLE": "1"}
    start = time.perf_counter()
    try:
        proc = subprocess.run(args, cwd=tmp, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return time.perf_counter() - start, True
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"hx-run failed ({proc.returncode}): {' '.join(args)}\n"
                           f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return wall, False


def run(*, quick: bool, device: torch.device) -> dict:
    """Run ``hx-run`` once (stopped after ``TIMEOUT_S``) and return its wall time and throughput."""
    overrides = [*(QUICK if quick else RUN), f"device={device}"]
    cfg = compose_config(overrides)
    env_cfg = cfg.env
    steps_per_episode = env_cfg.episode_length or env_cfg.n_states + 9
    with tempfile.TemporaryDirectory(prefix="hx-bench-") as tmp:
        if quick:
            copy_empty_store(Path(tmp) / "mlflow.db")
        wall, timed_out = timed_hx_run(overrides, Path(tmp), TIMEOUT_S)
    steps = int(cfg.experiment.episodes) * int(steps_per_episode)
    # stopped at TIMEOUT_S: wall_s is a lower bound, env_steps_per_s an upper one
    return {"command": "hx-run " + " ".join(overrides), "episodes": int(cfg.experiment.episodes),
            "env_steps": steps, "wall_s": wall, "env_steps_per_s": steps / wall, "timed_out": timed_out}
