"""Resume on the chain: SIGKILL and SIGTERM mid-run, a rerun with other overrides, a diverged fit,
and the same seed twice; each compared with one uninterrupted reference run (tests/resume_support.py)."""
from __future__ import annotations

import signal

from mlflow.tracking import MlflowClient
from resume_support import (
    CASES,
    _histories,
    _only_run,
    _run,
    _start_and_wait_for_checkpoint,
    diverged_fit,
    same_seed_twice,
    sigkill_then_rerun,
    stop_with,
)


def test_sigkill_after_a_checkpoint_then_rerun_resumes_into_the_same_run(tmp_path, reference):
    sigkill_then_rerun(tmp_path, "chain", reference)


def test_sigterm_saves_a_checkpoint_stops_and_the_rerun_finishes_the_same_run(tmp_path, reference):
    overrides = CASES["chain"]
    proc, stderr, first = stop_with(tmp_path, signal.SIGTERM, overrides)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "Resume with: hx-run " in stderr and f"hydra.run.dir={tmp_path / 'stopped'}" in stderr
    saved = {p.name for p in (tmp_path / "stopped" / "hx" / "checkpoints").glob("step-*.pt")}
    assert saved - first, "SIGTERM saved no new checkpoint"
    histories = _histories(f"sqlite:///{tmp_path / 'mlflow.db'}")
    stopped = [h["run"] for h in histories.values() if "hx.preempted" in h["run"].data.tags]
    assert len(stopped) == 1 and stopped[0].info.status == "KILLED"

    _run(tmp_path, "stopped", overrides)
    resumed = _only_run(tmp_path)
    assert resumed["run"].info.run_id == stopped[0].info.run_id
    assert resumed["run"].info.status == "FINISHED"
    assert resumed["metrics"] == reference("chain")


def test_a_rerun_with_other_overrides_is_refused_and_logs_nothing(tmp_path):
    overrides = CASES["chain"]
    proc = _start_and_wait_for_checkpoint(tmp_path, "killed", overrides)
    proc.kill()
    proc.wait(timeout=60)
    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    before = client.search_runs(client.get_experiment_by_name("hx").experiment_id)
    other = _run(tmp_path, "killed", [*overrides, "seed=7"], check=False)
    assert other.returncode == 2
    assert "seed: checkpoint 0, now 7" in other.stderr
    assert "hydra.run.dir" in other.stderr
    after = client.search_runs(client.get_experiment_by_name("hx").experiment_id)
    assert [r.info.run_id for r in after] == [r.info.run_id for r in before]
    assert after[0].info.status == "RUNNING"  # the killed run is untouched, still resumable


def test_a_diverged_fit_stops_the_run_failed_with_its_step_and_a_saved_state(tmp_path):
    diverged_fit(tmp_path, "chain")


def test_the_same_seed_twice_gives_the_same_metrics_and_another_seed_does_not(tmp_path, reference):
    same_seed_twice(tmp_path, "chain", reference)
