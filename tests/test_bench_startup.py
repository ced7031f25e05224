"""The start-up benchmark (benchmarks/startup.py): what it times is what it says, and ``python -m
benchmarks.run --quick --only startup`` writes its section. As in tests/test_bench.py, no timing is
asserted beyond being a positive, finite number of seconds."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from benchmarks.startup import time_exit, time_first_progress

REPO = Path(__file__).resolve().parents[1]
COMMANDS = ["bare", "refusal", "class_refusal", "first_progress"]
FIGURES = [*(f"{c}_s" for c in COMMANDS), *(f"{c}_cpu_s" for c in COMMANDS),
           *(f"{c}_vs_bare" for c in COMMANDS[1:])]


def test_the_first_progress_line_is_timed_and_the_run_then_stopped(tmp_path):
    slow = "import sys, time; time.sleep(0.3); sys.stderr.write('explore:   0%|'); sys.stderr.flush(); time.sleep(120)"
    began = time.perf_counter()
    seconds, cpu = time_first_progress([sys.executable, "-c", slow], tmp_path, dict(os.environ))
    assert 0.3 <= seconds < 60 and 0 < cpu < seconds  # it slept most of the time it ran
    assert time.perf_counter() - began < 60  # killed at its progress line, not waited for


def test_a_run_that_ends_without_progress_is_an_error_with_its_output(tmp_path):
    with pytest.raises(RuntimeError, match=r"(?s)printed no progress line.*it broke"):
        time_first_progress([sys.executable, "-c", "import sys; sys.exit('it broke')"], tmp_path, dict(os.environ))


def test_a_refusal_must_exit_2_and_say_what_it_refuses(tmp_path):
    env = dict(os.environ)
    refuses = "import sys; sys.stderr.write(\"seed='abc' is not allowed\"); sys.exit(2)"
    busy = "import sys; sum(range(3 * 10**7)); sys.stderr.write(\"seed='abc' is not allowed\"); sys.exit(2)"
    wall, cpu = time_exit([sys.executable, "-c", busy], tmp_path, env, "seed='abc' is not allowed")
    assert 0.1 < cpu <= 1.1 * wall + 0.05  # a busy thread's CPU seconds, whatever else runs, and at most its wall time
    with pytest.raises(RuntimeError, match=r"exited 0 \(expected 2 saying"):
        time_exit([sys.executable, "-c", "pass"], tmp_path, env, "seed='abc' is not allowed")
    with pytest.raises(RuntimeError, match=r"exited 2 \(expected 2 saying 'other'\)"):
        time_exit([sys.executable, "-c", refuses], tmp_path, env, "other")


@pytest.mark.slow
def test_the_suite_writes_the_startup_section(tmp_path):
    out = tmp_path / "results.json"
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.run([sys.executable, "-m", "benchmarks.run", "--quick", "--only", "startup", "--out", str(out)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    section = json.loads(out.read_text())["startup"]
    for name in FIGURES:
        s = section[name]
        assert s["unit"] == ("x" if name.endswith("_vs_bare") else "s") and s["n"] == 1, name
        assert math.isfinite(s["median"]) and s["median"] > 0 and s["min"] <= s["median"] <= s["max"], name
    assert section["refusal_s"]["median"] > section["bare_s"]["median"]  # hx-run does more than python -c pass
    assert section["commands"]["refusal"] == "hx-run env=chain scale=smoke method=ours seed=abc"
    assert "hx-run refusal (seed=abc)" in proc.stdout and "startup_refusal_s" in proc.stdout  # the printed table
