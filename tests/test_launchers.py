"""Hydra launchers beyond the basic one: joblib (hydra/launcher=local), submitit (slurm, and its local
executor, which runs the same code path without a cluster)."""
from __future__ import annotations

import pytest
from hydra import compose, initialize_config_dir
from mlflow.tracking import MlflowClient

from hx import config_dir


# submitit_local nests its jobs too: the Table 2 slice below checks it under that launcher and ray
@pytest.mark.parametrize("launcher", ["local"])
def test_parallel_launchers_nest_every_job_under_the_sweep(hx_run, launcher):
    hx_run(f"hydra/launcher={launcher}", "scale=smoke", "env.n_states=5", "seed=0,1", multirun=True)
    client = MlflowClient(hx_run.uri)
    runs = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
    parent = [r for r in runs if r.data.tags.get("hx.sweep") == "true"]
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    assert len(parent) == 1 and parent[0].info.status == "FINISHED"
    assert sorted(r.info.run_name for r in children) == ["disagreement-chain-s0-explore",
                                                         "disagreement-chain-s1-explore"]
    assert all(r.data.tags["mlflow.parentRunId"] == parent[0].info.run_id for r in children)
    assert all(r.info.status == "FINISHED" and "transitions_explored" in r.data.metrics for r in children)


def test_the_slurm_preset_is_submitits_slurm_launcher():
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["hydra/launcher=slurm"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("SlurmLauncher")
    assert (launcher.gpus_per_node, launcher.timeout_min, launcher.max_num_timeout) == (1, 720, 0)


# The launchers are what is tested, so the two jobs are smaller than scale=smoke: half the steps of each
# stage, one evaluation before training and one after, evaluation episodes of 100 steps (the sweep's own
# env=halfcheetah is named on the command line so that env.max_episode_steps is a key of its config).
# Ray starts without its dashboard and with one CPU: one worker process, started once, runs the two jobs
# one after the other (each still a Ray task outside the sweep's process); a worker a job cost a second
# worker's imports of torch, MLflow and hx, about 20 s of CPU on the 2-core machine.
SMALL_TRANSFER = ["env=halfcheetah", "env.max_episode_steps=100", "experiment.steps=100", "transfer.warmup_steps=50",
                  "transfer.total_steps=200", "transfer.eval_every=1000"]
LAUNCHER_ARGS = {"submitit_local": [],
                 "ray": ["+hydra.launcher.ray.init.include_dashboard=false", "+hydra.launcher.ray.init.num_cpus=1"]}


@pytest.mark.parametrize("launcher", ["submitit_local", "ray"])
def test_a_two_job_slice_of_table2_runs_under_submitit_and_ray(hx_run, launcher):
    # Table 2's sweep with everything pinned but the task agent's SAC set: 2 transfer jobs.
    hx_run("paper=table2", f"hydra/launcher={launcher}", *LAUNCHER_ARGS[launcher], "scale=smoke", "method=ours",
           "transfer.warmup=true", "seed=0", *SMALL_TRANSFER, multirun=True)
    client = MlflowClient(hx_run.uri)
    runs = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
    (parent,) = [r for r in runs if r.data.tags.get("hx.sweep") == "true"]
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parent.info.run_id]
    assert parent.data.tags["hx.sweep_name"] == "table2" and parent.info.status == "FINISHED"
    assert len(children) == 2 and all(r.info.status == "FINISHED" for r in children)
    assert sorted(r.data.params["transfer.agent.learning_rate"] for r in children) == ["0.0003", "0.001"]
    for run in children:
        assert "final_return" in run.data.metrics
        assert [m.step for m in client.get_metric_history(run.info.run_id, "eval/return")] == [150, 200]
