"""A sweep's parent run carries the comparison (issue 35, point 6): a name from the sweep's overrides,
a param per override, tag hx.group_by, and per group of jobs that differ only by seed the mean of
their headline metric as the parent's own metric (``coverage/<label>``). One real sweep, run as a user
would (hx-run -m in a process of its own), then units of the name and of the grouping on a store."""
from __future__ import annotations

import os

import numpy as np
import pytest
from forked_cli import run_cli
from mlflow.tracking import MlflowClient
from store_template import seed_store

from hx.analysis.store import find_runs, metric_history
from hx.run import sweep_curves
from hx.run.sweep_spec import GROUP_TAG, NAME_LIMIT, SweepSpec, mlflow_key, read
from hx.store.tracking import Run

# 100 env steps a job (smoke's 200 halved): coverage is logged at 50 and 100, the two points a curve needs.
SWEEP = ["env=acrobot", "method=disagreement,random", "seed=0,1", "scale=smoke", "experiment.steps=100"]


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The smoke sweep of two methods x two seeds, run once: (process, client, parent run, its children)."""
    tmp = tmp_path_factory.mktemp("ui-sweep")
    seed_store(tmp / "mlflow.db", cwd=tmp)
    uri = f"sqlite:///{tmp / 'mlflow.db'}"
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1"}
    proc = run_cli(["-m", f"hydra.sweep.dir={tmp / 'multirun'}", f"tracking.uri={uri}", *SWEEP], cwd=tmp, env=env,
                   timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    client = MlflowClient(uri)
    (experiment,) = [e for e in client.search_experiments() if e.name == "hx"]
    (parent,) = [r for r in client.search_runs([experiment.experiment_id]) if r.data.tags.get("hx.sweep") == "true"]
    return proc, client, parent, find_runs(client, "hx", parent=parent.info.run_id)


@pytest.mark.slow  # a real sweep of four smoke jobs
def test_the_parent_is_named_after_the_sweep_and_has_its_overrides_as_params(sweep):
    proc, _, parent, children = sweep
    assert len(children) == 4 and all(r.info.status == "FINISHED" for r in children)
    assert parent.info.run_name == "env=acrobot method=disagreement,random seed=0,1 scale=smoke experiment.steps=100"
    assert parent.data.params == {"env": "acrobot", "method": "disagreement,random", "seed": "0,1", "scale": "smoke",
                                  "experiment.steps": "100"}
    assert parent.data.tags[GROUP_TAG] == "method" and parent.data.tags["hx.sweep_name"] == "sweep"
    assert ("[hx] the parent run charts each group's mean over its seeds: coverage/disagreement (n=2), "
            "coverage/random (n=2)") in proc.stdout


@pytest.mark.slow
def test_the_parent_charts_each_methods_mean_coverage_over_its_seeds(sweep):
    _, client, parent, children = sweep
    assert set(parent.data.metrics) == {"coverage/disagreement", "coverage/random"}
    for method in ("disagreement", "random"):
        histories = [metric_history(client, r.info.run_id, "coverage") for r in children
                     if r.data.tags["method"] == method]
        assert len(histories) == 2 and np.array_equal(histories[0][0], histories[1][0])
        steps, values = metric_history(client, parent.info.run_id, f"coverage/{method}")
        assert np.array_equal(steps, histories[0][0]) and len(steps) >= 2
        np.testing.assert_allclose(values, (histories[0][1] + histories[1][1]) / 2, rtol=1e-12)
        # each step logged once: the history has as many points as steps
        assert len(client.get_metric_history(parent.info.run_id, f"coverage/{method}")) == len(steps)
    # logging the same curves again adds nothing (a continued sweep logs only what changed)
    assert sweep_curves.log(client, parent.info.run_id, sweep_curves.group_curves(client, children)) == 0


# ---- units: the name, and the groups on a store of hand-made runs ------------------------------------
def test_a_presets_name_comes_first_its_grid_is_swept_and_where_files_go_is_left_out():
    spec = read(["paper=table1", "scale=smoke", "transfer.warmup=true", "hydra.sweep.dir=/x",
                 "tracking.uri=sqlite:///a.db", "hydra/launcher=local"],
                {"env": "halfcheetah", "method": "ours,max,disagreement,icm,sac", "transfer.warmup": "true,false",
                 "seed": "0,1,2"}, preset="table1")
    assert spec.name() == ("table1 env=halfcheetah method=ours,max,disagreement,icm,sac seed=0,1,2 scale=smoke "
                           "transfer.warmup=true")
    assert spec.params() == {"env": "halfcheetah", "method": "ours,max,disagreement,icm,sac", "seed": "0,1,2",
                             "paper": "table1", "scale": "smoke", "transfer.warmup": "true"}
    assert spec.group_keys() == ["method"]  # the typed transfer.warmup=true pinned the grid's key


def test_long_sweeps_are_shortened_and_keys_mlflow_refuses_are_spelled_safely():
    spec = read(["seed=range(0,40)", "sac@transfer.agent=exp,sac_v1", "reward.space=choice(next_state,output)"])
    assert spec.name().startswith("seed=0,1,2,") and ",+" in spec.name().split()[0]
    assert len(spec.name()) <= NAME_LIMIT
    assert spec.params()["seed"] == ",".join(str(i) for i in range(40))
    assert spec.params()["sac_transfer.agent"] == "exp,sac_v1"
    assert spec.group_keys() == ["sac@transfer.agent", "reward.space"]
    assert mlflow_key("disagreement reward.space=output a//b") == "disagreement reward.space:output a/b"
    assert SweepSpec().name() == "sweep" and read(["seed=0,1"]).group_keys() == []
    long = read([f"k{i}=value_{i}" for i in range(30)])
    assert len(long.name()) == NAME_LIMIT and long.name().endswith("...")


def _job(uri, parent, method, seed, space, coverage, status="FINISHED"):
    tags = {"method": method, "env": "acrobot", "experiment": "explore", "seed": str(seed), "scale": "smoke",
            "overrides": f"env=acrobot method={method} seed={seed} reward.space={space} scale=smoke"}
    run = Run(uri, "hx", run_name=f"{method}-s{seed}", tags=tags, parent_run_id=parent)
    run.log_params({"reward.space": space})
    for step, value in enumerate(coverage):
        run.log_metrics({"coverage": value}, step=100 * (step + 1))
    run.end(status)


def test_two_settings_of_a_method_are_two_curves_and_unfinished_jobs_do_not_count(tmp_path):
    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"  # a copied empty store: its making is not the question
    parent = Run(uri, "hx", run_name="p", tags={"hx.sweep": "true"})
    _job(uri, parent.run_id, "disagreement", 0, "next_state", [0.1, 0.2])
    _job(uri, parent.run_id, "disagreement", 1, "next_state", [0.3, 0.4])
    _job(uri, parent.run_id, "disagreement", 0, "output", [0.5])  # stopped early: held at its last value
    _job(uri, parent.run_id, "disagreement", 1, "output", [0.7, 0.8])
    _job(uri, parent.run_id, "disagreement", 2, "output", [0.9, 0.9], status="FAILED")
    client = MlflowClient(uri)
    curves = {c.key: c for c in sweep_curves.log_on_parent(client, parent.run_id, "hx")}
    assert set(curves) == {"coverage/disagreement reward.space:next_state", "coverage/disagreement reward.space:output"}
    steps, values = metric_history(client, parent.run_id, "coverage/disagreement reward.space:next_state")
    assert steps.tolist() == [100, 200]
    np.testing.assert_allclose(values, [0.2, 0.3])
    _, values = metric_history(client, parent.run_id, "coverage/disagreement reward.space:output")
    np.testing.assert_allclose(values, [0.6, 0.65])
    assert curves["coverage/disagreement reward.space:output"].runs == 2


def test_a_transfer_is_compared_by_its_evaluation_return_and_a_group_without_metrics_by_nothing(tmp_path):
    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"
    parent = Run(uri, "hx", run_name="p", tags={"hx.sweep": "true"})
    run = Run(uri, "hx", run_name="t", tags={"method": "sac", "env": "halfcheetah", "experiment": "transfer",
                                              "seed": "0", "overrides": "method=sac"}, parent_run_id=parent.run_id)
    run.log_metrics({"coverage": 0.1, "eval/return": -5.0}, step=0)
    run.end()
    Run(uri, "hx", run_name="e", tags={"method": "ours", "env": "halfcheetah", "experiment": "explore",
                                        "seed": "0", "overrides": "method=ours"}, parent_run_id=parent.run_id).end()
    curves = sweep_curves.log_on_parent(MlflowClient(uri), parent.run_id, "hx")
    assert [c.key for c in curves] == ["eval/return/sac"]


def test_a_paper_presets_composed_config_names_its_parent_after_the_preset_and_its_grid():
    from hydra import compose, initialize_config_dir

    from hx import config_dir
    from hx.run.sweep_spec import of_config, preset_name

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["paper=table1", "scale=smoke"], return_hydra_config=True)
    spec = of_config(cfg)
    assert preset_name(cfg) == "table1" and spec.name().startswith("table1 ")
    assert "paper=" not in spec.name() and "scale=smoke" in spec.name()
    assert spec.params()["method"] == "ours,max,disagreement,icm,sac" and spec.group_keys()[0] == "method"


def test_curves_that_cannot_be_made_are_one_line_and_never_fail_the_sweep(tmp_path, capsys):
    from hx.run.sweep_parent import print_curves

    parent = Run(f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}", "hx", run_name="p", tags={"hx.sweep": "true"})
    parent.experiment_id = "999"  # an experiment the store does not have: reading the jobs fails
    capsys.readouterr()  # what was printed before (MLflow's lines as it opened the store)
    print_curves(parent)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("[hx] no per-group curves on the parent run: "), err
    assert MlflowClient(parent.uri).get_run(parent.run_id).data.metrics == {}
