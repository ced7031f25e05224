"""Ctrl-C stops a sweep (issue 35, point 3): the running job stops within checkpoint.stop_wait_s
(saved at an episode end if one comes, else without a checkpoint), no further job starts, the parent
run ends KILLED with the command that continues it, and that same command - no hydra.sweep.dir -
finishes the sweep in its directory. A Ctrl-C in the start-up is one line. The units below check the
wait and the choice of directory without running a job."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hx.core.checkpoint import Checkpoints, Preempted
from hx.core.config import ConfigError
from hx.run import sweep_state
from hx.run.sweep_state import continued

# Two jobs: the first (ours) runs long enough to be stopped; the second (random actions, seconds) is the
# job that has not started when Ctrl-C comes, which the same command then runs.
SWEEP = ["-m", "env=acrobot", "method=ours,random", "seed=0", "scale=smoke"]


# ---- the wait for an episode end after a Ctrl-C ------------------------------------------------
def _with_handlers(store: Checkpoints):
    store.install_signal_handlers()
    return store


def test_a_ctrl_c_with_no_episode_end_in_sight_stops_without_a_checkpoint_after_the_wait(tmp_path):
    store = _with_handlers(Checkpoints(tmp_path, every=0, stop_wait_s=1))
    try:
        os.kill(os.getpid(), signal.SIGINT)
        started = time.time()
        with pytest.raises(Preempted) as err:
            while time.time() - started < 10:  # a loop that never reaches its boundary
                time.sleep(0.01)
        assert 0.5 < time.time() - started < 5
        assert not err.value.saved and err.value.signum == signal.SIGINT and store.files() == []
        assert str(err.value) == ("stopped by SIGINT without a checkpoint (no episode end came within 1 s); "
                                  "a rerun continues from the start")
    finally:
        store.restore_signal_handlers()
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_episode_end_within_the_wait_saves_there_and_nothing_fires_later(tmp_path):
    store = _with_handlers(Checkpoints(tmp_path, every=0, stop_wait_s=1))
    try:
        os.kill(os.getpid(), signal.SIGINT)
        with pytest.raises(Preempted) as err:
            store.at_boundary(12, lambda: {"x": 1})
        assert err.value.saved and err.value.step == 12 and [p.name for p in store.files()] == ["step-12.pt"]
        time.sleep(1.5)  # the wait's alarm was cancelled when the boundary came
    finally:
        store.restore_signal_handlers()


def test_stop_wait_null_waits_for_the_boundary_however_long(tmp_path):
    store = _with_handlers(Checkpoints(tmp_path, every=0, stop_wait_s=None))
    try:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(1.2)  # no alarm: nothing is raised while the loop runs on
        assert store.stop_signal == signal.SIGINT and store.files() == []
        with pytest.raises(Preempted):
            store.at_boundary(5, dict)
    finally:
        store.restore_signal_handlers()


def test_a_stop_wait_below_one_second_is_refused_naming_the_key(tmp_path):
    with pytest.raises(ConfigError, match=r"checkpoint\.stop_wait_s.*0.*null or an integer >= 1"):
        Checkpoints(tmp_path, every=0, stop_wait_s=0)


# ---- which directory the same command continues ------------------------------------------------
def _sweep(launch: Path, when: str, overrides: list[str], status: str, **extra) -> Path:
    path = launch / "multirun" / when
    sweep_state.write(path, overrides, status)
    if extra:
        state = json.loads((path / sweep_state.STATE_FILE).read_text())
        (path / sweep_state.STATE_FILE).write_text(json.dumps({**state, **extra}))
    return Path("multirun") / when


def test_the_same_overrides_in_any_order_continue_the_newest_stopped_sweep(tmp_path):
    same = ["env=acrobot", "method=ours,disagreement", "seed=0,1"]
    _sweep(tmp_path, "2026-01-01/10-00-00", same, "KILLED")
    newest = _sweep(tmp_path, "2026-01-02/09-00-00", same, "KILLED")
    _sweep(tmp_path, "2026-01-03/09-00-00", ["env=chain"], "KILLED")  # other overrides
    args = ["-m", "seed=0,1", "env=acrobot", "method=ours,disagreement", "hydra/launcher=local"]
    assert continued(args, tmp_path) == ([*args, f"hydra.sweep.dir={newest.as_posix()}"], newest)


def test_a_sweep_that_died_running_is_continued_and_one_running_now_is_not(tmp_path):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    died = _sweep(tmp_path, "2026-01-01/10-00-00", ["seed=0,1"], "RUNNING")
    state = json.loads((tmp_path / died / sweep_state.STATE_FILE).read_text())
    (tmp_path / died / sweep_state.STATE_FILE).write_text(json.dumps({**state, "pid": dead.pid}))
    assert continued(["-m", "seed=0,1"], tmp_path)[1] == died
    _sweep(tmp_path, "2026-01-02/10-00-00", ["seed=0,1"], "RUNNING", pid=os.getppid())  # alive: not ours to join
    assert continued(["-m", "seed=0,1"], tmp_path) == (["-m", "seed=0,1"], None)


@pytest.mark.parametrize("status", ["FINISHED", "FAILED"])
def test_a_sweep_that_ended_is_left_alone_and_a_new_one_starts(tmp_path, status):
    _sweep(tmp_path, "2026-01-01/10-00-00", ["seed=0,1"], "KILLED")
    _sweep(tmp_path, "2026-01-02/10-00-00", ["seed=0,1"], status)  # the newest with these overrides
    assert continued(["-m", "seed=0,1"], tmp_path) == (["-m", "seed=0,1"], None)


@pytest.mark.parametrize("args", [["seed=0,1"], ["-m", "seed=0,1", "hydra.sweep.dir=elsewhere"],
                                  ["-m", "seed=0,1", "rerun=true"], ["-m", "seed=0,1,2"]])
def test_no_continuation_without_m_with_a_sweep_dir_with_rerun_or_other_overrides(tmp_path, args):
    _sweep(tmp_path, "2026-01-01/10-00-00", ["seed=0,1"], "KILLED")
    if "rerun=true" in args:
        _sweep(tmp_path, "2026-01-01/11-00-00", ["seed=0,1", "rerun=true"], "KILLED")
    assert continued(args, tmp_path) == (args, None)


# ---- the real command --------------------------------------------------------------------------
def _command(tmp: Path) -> list[str]:
    return [sys.executable, "-m", "hx.cli", *SWEEP, f"tracking.uri=sqlite:///{tmp / 'mlflow.db'}"]


def _env() -> dict:
    return {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}


def _start(tmp: Path) -> subprocess.Popen:
    from store_template import seed_store

    seed_store(tmp / "mlflow.db", cwd=tmp)
    return subprocess.Popen(_command(tmp), cwd=tmp, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def _wait_for(proc: subprocess.Popen, found, what: str, timeout: float = 300) -> None:
    deadline = time.time() + timeout
    while not found():
        if proc.poll() is not None or time.time() > deadline:
            proc.kill()
            out, err = proc.communicate()
            raise AssertionError(f"no {what} (exit {proc.returncode}):\n{out}\n{err}")
        time.sleep(0.05)


def _hx_lines(text: str) -> list[str]:
    return [line[line.index("[hx]"):] for line in text.splitlines() if "[hx]" in line]  # after a progress bar


def _runs(tmp: Path) -> tuple[list, list]:
    """The sweep parents and the job runs in the store, every metric's steps checked for repeats."""
    from resume_support import _histories

    runs = [h["run"] for h in _histories(f"sqlite:///{tmp / 'mlflow.db'}").values()]  # asserts no step twice
    return ([r for r in runs if r.data.tags.get("hx.sweep") == "true"],
            [r for r in runs if r.data.tags.get("hx.sweep") != "true"])


@pytest.mark.slow
def test_ctrl_c_stops_the_sweep_and_the_same_command_finishes_it(tmp_path):
    proc = _start(tmp_path)
    _wait_for(proc, lambda: list(tmp_path.glob("multirun/*/*/0/hx/mlflow_run_id")), "run of job 0")
    sweep_dir = next(tmp_path.glob("multirun/*/*/0")).parent
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, f"{out}\n{err}"
    assert "Traceback" not in out + err and "KeyboardInterrupt" not in out + err
    said = _hx_lines(err)
    typed = " ".join(["hx-run", *SWEEP, f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}"])
    assert said[-1].startswith("[hx] sweep stopped (Ctrl-C): parent run ") and said[-1].endswith(typed), said
    assert any(line.startswith("[hx] job #0: stopped by SIGINT") for line in said), said
    assert sorted(p.name for p in sweep_dir.iterdir() if p.is_dir() and p.name != ".hydra") == ["0"]
    (parent,), (job0,) = _runs(tmp_path)  # no job after the first started
    assert parent.info.status == "KILLED" and parent.data.tags["hx.preempted"].endswith(typed)
    assert job0.info.status in ("KILLED", "FINISHED")  # FINISHED: its last steps came before the wait ended
    assert json.loads((sweep_dir / sweep_state.STATE_FILE).read_text())["status"] == "KILLED"

    again = subprocess.run(_command(tmp_path), cwd=tmp_path, env=_env(), capture_output=True, text=True,
                           timeout=900)
    assert again.returncode == 0, f"{again.stdout}\n{again.stderr}"
    assert f"[hx] continuing the stopped sweep in {sweep_dir.relative_to(tmp_path)}" in again.stdout
    parents, jobs = _runs(tmp_path)
    assert [p.info.run_id for p in parents] == [parent.info.run_id] and parents[0].info.status == "FINISHED"
    assert len(jobs) == 2 and {j.info.status for j in jobs} == {"FINISHED"}, [j.info.status for j in jobs]
    assert {j.data.tags["mlflow.parentRunId"] for j in jobs} == {parent.info.run_id}
    assert job0.info.run_id in {j.info.run_id for j in jobs}  # job 0 continued its own run
    assert len({j.data.tags["overrides"] for j in jobs}) == 2
    assert json.loads((sweep_dir / sweep_state.STATE_FILE).read_text())["status"] == "FINISHED"
    assert [p.parent for p in tmp_path.glob("multirun/*/*/hx_sweep.json")] == [sweep_dir]  # no second sweep


@pytest.mark.slow
def test_ctrl_c_in_the_start_up_prints_one_line_and_leaves_nothing_running(tmp_path):
    proc = _start(tmp_path)
    _wait_for(proc, lambda: list(tmp_path.glob("multirun/*/*")), "sweep directory", timeout=120)
    proc.send_signal(signal.SIGINT)  # while the parent run opens: before any job
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, f"{out}\n{err}"
    assert "Traceback" not in out + err and "KeyboardInterrupt" not in out + err
    (line,) = _hx_lines(out + err)
    assert line.startswith(("[hx] sweep stopped (Ctrl-C): parent run ",
                            "[hx] interrupted (Ctrl-C) before any run was opened; nothing was logged")), line
    parents, jobs = _runs(tmp_path) if (tmp_path / "mlflow.db").is_file() else ([], [])
    assert jobs == [] and all(p.info.status == "KILLED" for p in parents)
    assert len(parents) == (1 if line.startswith("[hx] sweep stopped") else 0)
