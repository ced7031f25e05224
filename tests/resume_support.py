"""What the resume tests share: the cases, running hx-run in a subprocess, waiting for a checkpoint,
and the checks more than one case runs. Each case's uninterrupted reference run is conftest's
module fixture ``reference``: a test file holds the tests of one case, so that the workers of
``make test`` run the cases side by side and each reference runs once."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from forked_cli import run_cli, start_cli
from mlflow.tracking import MlflowClient
from store_template import seed_store

# Long enough that the kill lands before the end, short enough for the suite: checkpoints at every
# episode end (the chain's episodes are 49 steps; acrobot's are cut to 40). The tests stop a run once
# its first checkpoint is on disk: the chain's 4 episodes leave three after it. The chain's model
# fits 2 minibatch steps per env step (10 at scale=smoke): its state is still saved and restored.
CASES = {
    "chain": ["scale=smoke", "experiment.episodes=4", "experiment.stop_when_complete=false",
              "checkpoint.every=49", "model.fit.steps=2"],
    "acrobot": ["env=acrobot", "scale=smoke", "env.max_episode_steps=40", "experiment.steps=600",
                "checkpoint.every=50"],
    # exploration (200 steps, checkpointed in hx's loop), warm-up (100), then the task agent inside
    # SB3's learn (checkpointed there) to step 500: the kill lands in the training stage (at its
    # checkpoint of step 300 or 350), and the task agent's losses, logged every 100 steps, and its
    # evaluations are compared after the resume too (at 400 and 500)
    "transfer": ["env=halfcheetah", "method=disagreement", "scale=smoke", "env.max_episode_steps=50",
                 "transfer.total_steps=500", "experiment.train_log_every=100", "checkpoint.every=50"],
}
FIRST_CHECKPOINT_AFTER = {"transfer": 300}  # kill only after a checkpoint of that step or later


def _command(tmp: Path, run_dir: str, overrides: list[str]) -> list[str]:
    seed_store(tmp / "mlflow.db", cwd=tmp)  # every case's first run opens its store
    return [sys.executable, "-m", "hx.cli", f"hydra.run.dir={tmp / run_dir}",
            f"tracking.uri=sqlite:///{tmp / 'mlflow.db'}", *overrides]


def _env() -> dict:
    return {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}


def _run(tmp: Path, run_dir: str, overrides: list[str], check: bool = True) -> subprocess.CompletedProcess:
    proc = run_cli(_command(tmp, run_dir, overrides)[3:], cwd=tmp, env=_env(), timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"hx-run failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def _checkpoint_steps(directory: Path) -> list[int]:
    return [int(p.stem.split("-")[1]) for p in directory.glob("step-*.pt")]


def _start_and_wait_for_checkpoint(tmp: Path, run_dir: str, overrides: list[str], after: int = 0):
    """The run started (forked where it can be: forked_cli.start_cli), once it has a checkpoint of
    step ``after`` or later on disk."""
    proc = start_cli(_command(tmp, run_dir, overrides)[3:], cwd=tmp, env=_env())
    checkpoints = tmp / run_dir / "hx" / "checkpoints"
    deadline = time.time() + 300
    while not [s for s in _checkpoint_steps(checkpoints) if s >= after]:
        if proc.poll() is not None:
            raise AssertionError(f"hx-run ended ({proc.returncode}) before its first checkpoint:\n"
                                 f"{proc.communicate()[1]}")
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
    out: dict[str, dict] = {}
    experiment = client.get_experiment_by_name("hx")
    if experiment is None:  # a store made (tests/store_template.py) in which no run was opened
        return out
    for run in client.search_runs(experiment.experiment_id):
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


def sigkill_then_rerun(tmp_path: Path, case: str, reference) -> None:
    """SIGKILL after a checkpoint, rerun the same command: it resumes into the same run, and every
    step of every metric equals the uninterrupted reference's."""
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
    tags = resumed["run"].data.tags
    assert tags["hx.resumed_from"].startswith("env step ")
    assert tags["hx.resumed_commits"] == tags["git_commit"]  # resumed once, by the code that started it
    assert resumed["metrics"] == reference(case)  # every step of every metric, exactly
    assert len(resumed["metrics"]) >= 3
    assert not list((tmp_path / "killed" / "hx" / "checkpoints").glob("*.pt"))  # removed once finished


def diverged_fit(tmp_path: Path, env: str) -> None:
    """A fit whose loss turns nan stops the run FAILED, naming the step, with its state saved."""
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


def same_seed_twice(tmp_path: Path, case: str, reference) -> None:
    """The same seed gives the reference's metrics exactly; another seed does not."""
    for name, seed in (("again", 0), ("other", 1)):
        (tmp_path / name).mkdir()
        _run(tmp_path / name, "run", [*CASES[case], f"seed={seed}"])
    assert _only_run(tmp_path / "again")["metrics"] == reference(case)
    assert _only_run(tmp_path / "other")["metrics"] != reference(case)


def stop_with(tmp: Path, sig: int, overrides: list[str]):
    """A run into ``tmp/stopped`` sent ``sig`` once its first checkpoint is on disk: the finished process,
    its stderr, and the checkpoint files there were when the signal went."""
    proc = _start_and_wait_for_checkpoint(tmp, "stopped", overrides)
    first = {p.name for p in (tmp / "stopped" / "hx" / "checkpoints").glob("step-*.pt")}
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=120)
    return proc, stderr, first
