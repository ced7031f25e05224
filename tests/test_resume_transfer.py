"""Resume in a transfer's task stage (SIGKILL inside SB3's learn), and a Slurm-style requeue by
submitit's local executor."""
from __future__ import annotations

import os
import signal
import time

from forked_cli import start_cli
from resume_support import _children, _env, _histories, sigkill_then_rerun
from store_template import seed_store


def test_sigkill_after_a_checkpoint_then_rerun_resumes_into_the_same_run(tmp_path, reference):
    sigkill_then_rerun(tmp_path, "transfer", reference)


def test_submitit_requeues_a_preempted_job_and_it_resumes_into_the_same_run(tmp_path):
    # submitit's local executor runs the job in a child of a controller whose pid is the job id;
    # USR2 is submitit's preemption signal: the job saves at its next episode end, submitit requeues
    # it, and the requeued job resumes from that checkpoint. Sent once the first of 4 episodes is
    # logged: the job saves at the end of the second and the requeued one runs the other two. The
    # controller and the jobs are interpreters of their own whatever starts the sweep (start_cli forks it).
    # The model fits 2 minibatch steps per env step (10 at scale=smoke): what is requeued is the same.
    episodes = 4
    args = ["-m", "hydra/launcher=submitit_local", "scale=smoke", "model.fit.steps=2",
            f"experiment.episodes={episodes}", "experiment.stop_when_complete=false", "checkpoint.every=0",
            f"hydra.sweep.dir={tmp_path / 'sweep'}", f"tracking.uri=sqlite:///{seed_store(tmp_path / 'mlflow.db')}"]
    sweep = start_cli(args, cwd=tmp_path, env=_env())
    jobs, deadline = tmp_path / "sweep" / ".submitit", time.time() + 300
    while True:  # until the job has logged its first episode
        logs = [p for p in jobs.rglob("*_log.err") if p.parent.name.isdigit()] if jobs.is_dir() else []
        if logs and "episode=1," in logs[0].read_text():
            break
        assert sweep.poll() is None, f"the sweep ended early:\n{sweep.communicate()[1][-3000:]}"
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
