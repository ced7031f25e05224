"""The start-up benchmark (benchmarks/startup.py): what it times is what it says, and ``python -m
benchmarks.run --quick`` writes its section (tests/test_bench.py, from the suite's one quick run). No
timing is asserted beyond being a positive, finite number of seconds."""
from __future__ import annotations

import os
import sys
import time

import pytest

from benchmarks.startup import time_exit, time_first_progress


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

