"""Every continuous env x method explores end to end at scale=smoke and logs coverage to MLflow."""
from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from mlflow.tracking import MlflowClient
from store_template import seed_store

from hx.cli.validation import validate
from hx.core.config import ConfigError
from hx.run.job import Job
from hx.run.lifecycle import run_tracked

ENVS = ["acrobot", "antmaze", "hand_block", "halfcheetah"]
METHODS = ["ours", "max", "disagreement", "disagreement_diff", "icm", "rnd", "random"]
ENV_COUNT_METRIC = {"acrobot": "angle_bins_visited", "antmaze": "cells_visited",
                    "hand_block": "orientation_bins_visited", "halfcheetah": "pitch_velocity_bins_visited"}


@pytest.fixture
def explore(compose_cfg, tmp_path, monkeypatch):
    """explore(*overrides) -> (MlflowClient, the run) after an in-process hx run into tmp_path."""
    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)

    def _explore(*overrides):
        cfg = compose_cfg([*overrides, f"tracking.uri={uri}"])
        validate(cfg)
        run_tracked(cfg, Job.current())
        client = MlflowClient(uri)
        runs = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
        assert len(runs) == 1
        return client, runs[0]

    return _explore


# What is cut from a method's own smoke schedule, where it is not what is tested: differentiable
# disagreement's 100 actor steps after each refit (10 go through the same code).
SHORTER = {"disagreement_diff": ["policy.updates=10"]}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("env", ENVS)
def test_every_env_and_method_explores_at_smoke_scale(explore, tmp_path, env, method):
    # 60 of smoke's 200 steps: 30 random warm-up steps, the model's refit at step 30 (every 30), the
    # policy trained on it acting for the other 30, the last refit at 60; coverage every 15.
    client, run = explore(f"env={env}", f"method={method}", "scale=smoke", "experiment=explore",
                          "experiment.steps=60", "experiment.log_every=15", "experiment.warmup_steps=30",
                          "model.fit.every=30", *SHORTER.get(method, []))
    assert run.info.status == "FINISHED"
    assert run.data.tags["method"] == method and run.data.tags["env"] == env
    history = client.get_metric_history(run.info.run_id, "coverage")
    assert [m.step for m in history] == [15, 30, 45, 60]  # step = env steps, every log_every
    values = [m.value for m in history]
    assert 0 < values[0] <= values[-1] <= 1 and values == sorted(values)
    assert run.data.metrics[ENV_COUNT_METRIC[env]] >= 1
    assert run.data.metrics["final_coverage"] == values[-1]
    if method != "random":
        assert np.isfinite(run.data.metrics["model_loss" if method != "rnd" else "rnd_loss"])
    artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
    expected = {"buffer.npz", "coverage.png", "visits.png", "config.yaml"}
    expected |= set() if method == "random" else {"policy.zip"}
    assert expected <= artifacts
    saved = np.load(tmp_path / "hx" / "buffer.npz")
    assert saved["obs"].shape[0] == saved["act"].shape[0] == saved["next_obs"].shape[0] == 60


def test_halfcheetah_logs_the_running_return_of_each_episode(explore):
    # 40-step episodes in 100 steps: two end, the third is cut off
    client, run = explore("env=halfcheetah", "method=random", "scale=smoke", "experiment=explore",
                          "env.max_episode_steps=40", "experiment.steps=100")
    returns = client.get_metric_history(run.info.run_id, "task_return")
    assert [m.step for m in returns] == [40, 80]
    assert all(np.isfinite(m.value) and m.value != 0 for m in returns)


def test_the_saved_policy_loads_in_sb3_and_acts(explore, tmp_path):
    from stable_baselines3 import SAC

    explore("env=acrobot", "method=disagreement", "scale=smoke", "experiment.steps=60", "experiment.warmup_steps=30",
            "model.fit.every=30")  # a policy trained after the refit at 30, saved at 60
    agent = SAC.load(tmp_path / "hx" / "policy.zip", device="cpu")
    obs = np.load(tmp_path / "hx" / "buffer.npz")["obs"][:3]
    action, _ = agent.predict(obs, deterministic=True)
    assert action.shape == (3, 1) and np.all(np.abs(action) <= 1)


@pytest.mark.parametrize("overrides,names", [
    (["env=antmaze", "policy=mcts"], ["policy='mcts'", "env=antmaze"]),
    (["env=chain", "policy=sac_imagination"], ["policy='sac_imagination'", "env=chain"]),
    (["env=chain", "method=rnd"], ["policy='sac_reward'", "env=chain"]),
    (["env=acrobot", "method=ours", "reward=jrd"], ["reward='jrd'", "max_ensemble"]),
    (["env=acrobot", "method=random", "policy=sac_imagination"], ["sac_imagination", "model=none"]),
    (["env=acrobot", "experiment.warmup_steps=20000"], ["experiment.warmup_steps=20000"]),
    (["env=acrobot", "sac.alpha=-1"], ["sac.alpha=-1"]),
    (["env=acrobot", "policy.n_actors=0"], ["policy.n_actors=0"]),
])
def test_mismatched_choices_fail_at_start_up_naming_them(compose_cfg, overrides, names):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(overrides))
    for name in names:
        assert name in str(err.value)


def test_a_missing_simulator_gives_an_install_hint(compose_cfg, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "gymnasium_robotics" else real(name, *a))
    with pytest.raises(ConfigError, match=r"pip install 'hx\[robotics\]'"):
        validate(compose_cfg(["env=antmaze", "method=ours"]))


def test_a_mismatch_stops_hx_run_before_any_run(hx_run, tmp_path):
    proc = hx_run("env=antmaze", "policy=mcts", check=False)
    assert proc.returncode == 2
    assert "policy='mcts'" in proc.stderr and "env=antmaze" in proc.stderr
    assert not (tmp_path / "mlflow.db").exists()
