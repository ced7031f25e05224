"""hx-run end to end at scale=smoke into a temporary MLflow store, read back with mlflow.search_runs."""
from __future__ import annotations

from pathlib import Path

import mlflow
from mlflow.tracking import MlflowClient
from store_template import seed_store


def _runs(uri):
    mlflow.set_tracking_uri(uri)
    return mlflow.search_runs(experiment_names=["hx"], output_format="list")


def test_smoke_run_logs_metrics_tags_and_artifacts(hx_run):
    proc = hx_run("env=chain", "method=ours", "seed=3", "scale=smoke", "model=ensemble", "reward=jsd")
    (run,) = _runs(hx_run.uri)
    # The last lines say where the run is and how to open it, for the store actually used.
    assert f"`mlflow ui --backend-store-uri {hx_run.uri} --host 127.0.0.1 --port 5000`" in proc.stdout
    assert f"#/experiments/{run.info.experiment_id}/runs/{run.info.run_id}" in proc.stdout
    out_dir = hx_run.uri.removeprefix("sqlite:///").replace("mlflow.db", "run")
    resume = next(line for line in proc.stdout.splitlines() if "resume with: hx-run " in line)
    assert resume.endswith(
        f"env=chain method=ours seed=3 scale=smoke model=ensemble reward=jsd hydra.run.dir={out_dir}"
    )
    # Hydra's job log holds hx's lines (they go through logging), with time stamps.
    job_log = (Path(out_dir) / "cli.log").read_text()
    assert "[hx.run.lifecycle][INFO] [hx] done in" in job_log
    assert run.info.status == "FINISHED"
    tags = run.data.tags
    assert (tags["method"], tags["env"], tags["model"], tags["reward"], tags["policy"]) == (
        "ours", "chain", "ensemble", "jsd", "mcts")
    assert (tags["seed"], tags["scale"]) == ("3", "smoke")
    assert tags["mlflow.runName"] == "ours+model=ensemble+reward=jsd-chain-s3-explore"  # beyond the preset
    assert "git_commit" in tags
    # MLflow's standard source and user tags, and the settings that change numbers.
    assert tags["mlflow.source.name"] == "hx-run" and tags["mlflow.source.type"] == "LOCAL"
    assert tags["mlflow.user"] and tags["hx.output_dir"] == out_dir
    params = run.data.params
    assert int(params["runtime.torch_threads"]) >= 1 and params["runtime.device"] == "cpu"
    assert "runtime.OMP_NUM_THREADS" in params
    assert run.data.params["model.ensemble_size"] == "3"
    assert run.data.params["env.n_states"] == "40"
    client = MlflowClient(hx_run.uri)
    history = client.get_metric_history(run.info.run_id, "transitions_explored")
    assert [m.step for m in history] == [1, 2]
    values = [m.value for m in history]
    assert 0 < values[0] <= values[1] <= 1
    assert 0 < run.data.metrics["states_visited"] <= 1
    artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"config.yaml", "overrides.yaml", "versions.json", "coverage.png", "visits.png"} <= artifacts
    overrides = client.download_artifacts(run.info.run_id, "overrides.yaml")
    assert "reward=jsd" in open(overrides).read()


def test_random_method_runs_without_a_model(hx_run):
    hx_run("method=random", "scale=smoke", "experiment.episodes=3")
    (run,) = _runs(hx_run.uri)
    assert run.info.status == "FINISHED"
    assert "model_loss" not in run.data.metrics
    assert len(MlflowClient(hx_run.uri).get_metric_history(run.info.run_id, "transitions_explored")) == 3


def test_episodes_to_full_is_logged_when_every_transition_is_tried(hx_run):
    # A 3-state chain is covered by random actions within a few episodes of 12 steps.
    hx_run("method=random", "scale=smoke", "env.n_states=3", "experiment.episodes=20")
    (run,) = _runs(hx_run.uri)
    history = MlflowClient(hx_run.uri).get_metric_history(run.info.run_id, "transitions_explored")
    full = int(run.data.metrics["episodes_to_full"])
    assert history[-1].value == 1.0 and history[-1].step == full  # stopped when complete
    assert all(m.value < 1.0 for m in history[:-1])


def test_multirun_nests_every_job_under_one_parent(hx_run):
    # Nesting is what is tested: one episode of a 5-state chain each (a 40-state episode is 49 steps).
    hx_run("method=ours,random", "scale=smoke", "env.n_states=5", "experiment.episodes=1", multirun=True)
    runs = _runs(hx_run.uri)
    parents = [r for r in runs if r.data.tags.get("hx.sweep") == "true"]
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId")]
    assert len(parents) == 1 and len(children) == 2 and len(runs) == 3
    assert {c.data.tags["mlflow.parentRunId"] for c in children} == {parents[0].info.run_id}
    assert {c.data.tags["method"] for c in children} == {"ours", "random"}
    assert parents[0].info.status == "FINISHED"


def test_a_failing_job_does_not_stop_the_sweep_and_the_sweep_exits_non_zero(hx_run, tmp_path):
    """Job #1 fails inside its run (a render mode the env refuses when it is built, which start-up
    validation does not check); jobs #0 and #2 still run. Their method and length are not what is
    tested: random actions for one episode of a 5-state chain, into a copied empty store (its
    creation is not what is tested either)."""
    seed_store(tmp_path / "mlflow.db")
    proc = hx_run("scale=smoke", "method=random", "env.n_states=5", "experiment.episodes=1",
                  "+env.render_mode=ansi,nope,ansi", multirun=True, check=False)
    assert proc.returncode != 0
    assert "2 job(s) of the sweep failed" not in proc.stderr
    assert "1 job(s) of the sweep failed" in proc.stderr and "env.render_mode=nope" in proc.stderr
    client = MlflowClient(hx_run.uri)
    runs = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
    children = [r for r in runs if "mlflow.parentRunId" in r.data.tags]
    parent = next(r for r in runs if r.data.tags.get("hx.sweep") == "true")
    assert sorted(r.info.status for r in children) == ["FAILED", "FINISHED", "FINISHED"]
    failed = next(r for r in children if r.info.status == "FAILED")
    assert failed.data.params["env.render_mode"] == "nope"
    assert failed.data.tags["error"].startswith("ValueError")
    assert parent.info.status == "FAILED" and parent.data.tags["hx.failed_jobs"] == "#1"


def test_a_bad_config_in_one_job_is_reported_with_its_message(hx_run, tmp_path):
    # Job #0 runs (random actions, one episode, a copied empty store: its run is not what is tested);
    # #1 is refused.
    seed_store(tmp_path / "mlflow.db")
    proc = hx_run("scale=smoke", "method=random", "experiment.episodes=1", "env.n_states=5,1", multirun=True,
                  check=False)
    assert proc.returncode != 0
    assert "env.n_states=1 is not allowed" in proc.stderr
    assert "#1: env.n_states=1" in proc.stderr or "env.n_states=1" in proc.stderr.split("failed:")[-1]
