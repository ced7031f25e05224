"""Kill a running hx-run after its first checkpoint, rerun the same command, and compare with an
uninterrupted run of the same seed: one MLflow run, no metric step twice, the same values."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

# Long enough that the kill lands before the end, short enough for the suite: checkpoints at every
# episode end (the chain's episodes are 49 steps; acrobot's are cut to 40).
CASES = {
    "chain": ["scale=smoke", "experiment.episodes=10", "experiment.stop_when_complete=false",
              "checkpoint.every=49"],
    "acrobot": ["env=acrobot", "scale=smoke", "env.max_episode_steps=40", "experiment.steps=600",
                "checkpoint.every=50"],
    # exploration (200 steps, checkpointed in hx's loop), warm-up, then the task agent inside SB3's
    # learn (checkpointed there): the kill lands in the training stage
    "transfer": ["env=halfcheetah", "method=disagreement", "scale=smoke", "env.max_episode_steps=50",
                 "transfer.total_steps=1500", "checkpoint.every=50"],
}
FIRST_CHECKPOINT_AFTER = {"transfer": 300}  # kill only after a checkpoint of that step or later


def _command(tmp: Path, run_dir: str, overrides: list[str]) -> list[str]:
    return [sys.executable, "-m", "hx.cli", f"hydra.run.dir={tmp / run_dir}",
            f"tracking.uri=sqlite:///{tmp / 'mlflow.db'}", *overrides]


def _env() -> dict:
    return {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}


def _run(tmp: Path, run_dir: str, overrides: list[str], check: bool = True) -> subprocess.CompletedProcess:
    proc = subprocess.run(_command(tmp, run_dir, overrides), cwd=tmp, env=_env(), capture_output=True,
                          text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"hx-run failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def _checkpoint_steps(directory: Path) -> list[int]:
    return [int(p.stem.split("-")[1]) for p in directory.glob("step-*.pt")]


def _start_and_wait_for_checkpoint(tmp: Path, run_dir: str, overrides: list[str], after: int = 0) -> subprocess.Popen:
    proc = subprocess.Popen(_command(tmp, run_dir, overrides), cwd=tmp, env=_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    checkpoints = tmp / run_dir / "hx" / "checkpoints"
    deadline = time.time() + 300
    while not [s for s in _checkpoint_steps(checkpoints) if s >= after]:
        if proc.poll() is not None:
            raise AssertionError(f"hx-run ended ({proc.returncode}) before its first checkpoint:\n{proc.stderr.read()}")
        assert time.time() < deadline, "no checkpoint within 300 s"
        time.sleep(0.05)
    return proc


def _children(pid: int) -> list[int]:
    """The pids of the processes whose parent is ``pid`` (from /proc)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _histories(uri: str) -> dict[str, dict]:
    """run name -> {run, metrics: {key: [(step, value), ...]}} of every run in the store."""
    client = MlflowClient(uri)
    out = {}
    for run in client.search_runs(client.get_experiment_by_name("hx").experiment_id):
        metrics = {}
        for key in run.data.metrics:
            history = client.get_metric_history(run.info.run_id, key)
            steps = [m.step for m in history]
            assert len(steps) == len(set(steps)), f"{key} logged a step twice: {sorted(steps)}"
            metrics[key] = sorted((m.step, m.value) for m in history)
        out[run.info.run_id] = {"run": run, "metrics": metrics}
    return out


def _only_run(tmp: Path) -> dict:
    (only,) = _histories(f"sqlite:///{tmp / 'mlflow.db'}").values()
    return only


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """reference(case) -> the metrics of an uninterrupted run of that case (run once per module)."""
    done: dict[str, dict] = {}

    def _reference(case: str) -> dict:
        if case not in done:
            tmp = tmp_path_factory.mktemp(f"reference-{case}")
            _run(tmp, "run", CASES[case])
            done[case] = _only_run(tmp)["metrics"]
        return done[case]

    return _reference


@pytest.mark.parametrize("case", sorted(CASES))
def test_sigkill_after_a_checkpoint_then_rerun_resumes_into_the_same_run(tmp_path, case, reference):
    overrides = CASES[case]
    proc = _start_and_wait_for_checkpoint(tmp_path, "killed", overrides, FIRST_CHECKPOINT_AFTER.get(case, 0))
    proc.kill()
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert list((tmp_path / "killed" / "hx" / "checkpoints").glob("step-*.pt")), "the run ended before the kill"

    again = _run(tmp_path, "killed", overrides)
    assert "[hx] resuming MLflow run" in again.stdout
    resumed = _only_run(tmp_path)
    assert resumed["run"].info.status == "FINISHED"
    assert resumed["run"].data.tags["hx.resumed_from"].startswith("env step ")
    assert resumed["metrics"] == reference(case)  # every step of every metric, exactly
    assert len(resumed["metrics"]) >= 3
    assert not list((tmp_path / "killed" / "hx" / "checkpoints").glob("*.pt"))  # removed once finished


def test_sigterm_saves_a_checkpoint_stops_and_the_rerun_finishes_the_same_run(tmp_path, reference):
    overrides = CASES["chain"]
    proc = _start_and_wait_for_checkpoint(tmp_path, "stopped", overrides)
    first = {p.name for p in (tmp_path / "stopped" / "hx" / "checkpoints").glob("step-*.pt")}
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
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


@pytest.mark.parametrize("env", ["chain", "acrobot"])
def test_a_diverged_fit_stops_the_run_failed_with_its_step_and_a_saved_state(tmp_path, env):
    import torch

    proc = _run(tmp_path, "nan", [f"env={env}", "scale=smoke", "model.lr=1e30"], check=False)
    assert proc.returncode == 1
    assert "loss is nan at env step" in proc.stderr and "failed-step-" in proc.stderr
    (run,) = _histories(f"sqlite:///{tmp_path / 'mlflow.db'}").values()
    assert run["run"].info.status == "FAILED"
    assert "loss is nan at env step" in run["run"].data.tags["error"]
    (saved,) = (tmp_path / "nan" / "hx" / "checkpoints").glob("failed-step-*.pt")
    payload = torch.load(saved, weights_only=True)
    assert payload["state"]["run_id"] == run["run"].info.run_id


@pytest.mark.parametrize("case", ["acrobot", "chain"])
def test_the_same_seed_twice_gives_the_same_metrics_and_another_seed_does_not(tmp_path, case, reference):
    for name, seed in (("again", 0), ("other", 1)):
        (tmp_path / name).mkdir()
        _run(tmp_path / name, "run", [*CASES[case], f"seed={seed}"])
    assert _only_run(tmp_path / "again")["metrics"] == reference(case)
    assert _only_run(tmp_path / "other")["metrics"] != reference(case)


def test_submitit_requeues_a_preempted_job_and_it_resumes_into_the_same_run(tmp_path):
    # submitit's local executor runs the job in a child of a controller whose pid is the job id;
    # USR2 is submitit's preemption signal: the job saves at its next episode end, submitit requeues
    # it, and the requeued job resumes from that checkpoint.
    episodes = 60
    args = [sys.executable, "-m", "hx.cli", "-m", "hydra/launcher=submitit_local", "scale=smoke",
            f"experiment.episodes={episodes}", "experiment.stop_when_complete=false", "checkpoint.every=0",
            f"hydra.sweep.dir={tmp_path / 'sweep'}", f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}"]
    sweep = subprocess.Popen(args, cwd=tmp_path, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
    jobs, deadline = tmp_path / "sweep" / ".submitit", time.time() + 300
    while True:  # until the job has logged a few episodes
        logs = [p for p in jobs.rglob("*_log.err") if p.parent.name.isdigit()] if jobs.is_dir() else []
        if logs and "episode=3," in logs[0].read_text():
            break
        assert sweep.poll() is None, f"the sweep ended early:\n{sweep.stderr.read()[-3000:]}"
        assert time.time() < deadline, "the job logged no episodes within 300 s"
        time.sleep(0.1)
    (task,) = _children(int(logs[0].parent.name))
    os.kill(task, signal.SIGUSR2)
    _, stderr = sweep.communicate(timeout=600)
    assert sweep.returncode == 0, stderr[-3000:]
    text = "".join(p.read_text() for p in jobs.rglob("*_log.*"))
    assert "Requeued job" in text and "[hx] resuming MLflow run" in text
    runs = [h for h in _histories(f"sqlite:///{tmp_path / 'mlflow.db'}").values()
            if h["run"].data.tags.get("hx.sweep") != "true"]
    (job,) = runs
    assert job["run"].info.status == "FINISHED"
    assert "submitit requeues" in job["run"].data.tags["hx.preempted"]
    assert job["run"].data.tags["hx.resumed_from"].startswith("env step ")
    assert [s for s, _ in job["metrics"]["transitions_explored"]] == list(range(1, episodes + 1))
