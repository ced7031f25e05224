"""paper=lr_search: searches of the learning rates (Optuna studies), one per method, whose trials are
nested MLflow runs; a rerun resumes the searches; hx-report lr prints the best values (docs/tuning.md)."""
from __future__ import annotations

import os
import subprocess
import time

import pytest
from forked_cli import run_module
from omegaconf import OmegaConf

optuna = pytest.importorskip("optuna")

from store_template import seed_store  # noqa: E402

from hx.core.params import ConfigError  # noqa: E402
from hx.tune import storage as st  # noqa: E402
from hx.tune.plan import make_plan  # noqa: E402
from hx.tune.score import objective  # noqa: E402
from hx.tune.space import parse_space  # noqa: E402

# The chain at its smallest: one 19-step episode per job, the fastest model-based methods.
SMALL = ("paper=lr_search", "scale=smoke", "env=chain", "env.n_states=10", "experiment.episodes=1",
         "method=disagreement,max")
SEARCHES = ("lr_search-disagreement-smoke", "lr_search-max-smoke")


def hx(tmp_path, *args: str, module: str = "hx.cli") -> subprocess.CompletedProcess:
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1", "OMP_NUM_THREADS": "1"}
    proc = run_module(module, list(args), cwd=tmp_path, env=env, timeout=600)
    assert proc.returncode == 0, f"{module} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc


def children(client, parent_id: str) -> list:
    return client.search_runs(["1"], filter_string=f"tags.`mlflow.parentRunId` = '{parent_id}'")


def test_lr_search_nests_trials_under_the_sweep_and_resumes(tmp_path):
    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"
    first = hx(tmp_path, "-m", *SMALL, "hydra.sweeper.n_trials=1", f"hydra.sweep.dir={tmp_path / 'sweep1'}",
               f"tracking.uri={uri}")
    storage = f"sqlite:///{tmp_path / 'optuna.db'}"  # beside the MLflow store
    client = MlflowClient(uri)
    (parent,) = client.search_runs(["1"], filter_string="tags.`hx.sweep` = 'true'")
    for name in SEARCHES:
        search = optuna.load_study(study_name=name, storage=storage)
        (trial,) = search.get_trials()
        assert trial.state.name == "COMPLETE" and set(trial.params) == {"model.lr"}  # the chain's MCTS uses no SAC
        # sweep parent -> trial run -> the trial's job, each job with the trial's learning rate
        run = client.get_run(trial.user_attrs["hx.mlflow_run_id"])
        assert run.data.tags["mlflow.parentRunId"] == parent.info.run_id and run.info.status == "FINISHED"
        assert float(run.data.params["model.lr"]) == trial.params["model.lr"]
        assert run.data.metrics["objective"] == pytest.approx(trial.value)
        (job,) = children(client, run.info.run_id)
        assert job.data.tags["method"] == search.user_attrs["hx.settings"]["labels"]["method"]
        assert float(job.data.params["model.lr"]) == trial.params["model.lr"]
    references = [r for r in children(client, parent.info.run_id) if r.data.tags.get("method") == "random"]
    assert len(references) == 1 and "1 reference job(s)" in first.stdout  # shared by both searches

    # A rerun (another sweep directory, as a new `hx-run -m` gets) with more trials adds only the missing ones.
    second = hx(tmp_path, "-m", *SMALL, "hydra.sweeper.n_trials=2", f"hydra.sweep.dir={tmp_path / 'sweep2'}",
                f"tracking.uri={uri}")
    assert "reference job" not in second.stdout  # kept in the searches
    (new_parent,) = [r for r in client.search_runs(["1"], filter_string="tags.`hx.sweep` = 'true'")
                     if r.info.run_id != parent.info.run_id]
    assert sorted(r.data.tags["hx.trial"] for r in children(client, new_parent.info.run_id)) == ["1", "1"]
    best = {}
    for name in SEARCHES:
        search = optuna.load_study(study_name=name, storage=storage)
        assert [(t.number, t.state.name) for t in search.get_trials()] == [(0, "COMPLETE"), (1, "COMPLETE")]
        first_lr, second_lr = (t.params["model.lr"] for t in search.get_trials())
        assert first_lr != second_lr  # the resumed sampler does not redraw trial 0's value
        best[name] = search.best_params["model.lr"]

    report = hx(tmp_path, "lr", f"--uri={uri}", f"--out={tmp_path / 'report'}", module="hx.analysis.report").stdout
    for name in SEARCHES:
        (row,) = [line for line in report.splitlines() if line.startswith(name)]
        assert f"{best[name]:.3g}" in row.split() and " 2 " in row
    assert (tmp_path / "report" / "lr.csv").is_file()


def test_a_dead_sweeps_trial_is_failed_and_queued_again_with_its_values(tmp_path):
    storage = st.open_storage(f"sqlite:///{tmp_path / 'optuna.db'}", heartbeat_interval=1, grace_period=1)
    search = st.open_search(storage, "s", "maximize", "tpe", 0, 5, {"labels": {"method": "ours"}})
    trial = search.ask()
    lr = trial.suggest_float("model.lr", 1e-5, 1e-2, log=True)
    storage.record_heartbeat(trial._trial_id)  # then the sweep dies: no more heartbeats
    time.sleep(2.2)
    st.fail_stale(search)
    assert st.trial_counts(search) == {"FAIL": 1, "WAITING": 1}
    again = search.ask()  # the next sweep runs the same values first
    assert again.suggest_float("model.lr", 1e-5, 1e-2, log=True) == lr


def test_an_interrupted_trial_is_queued_again_and_other_settings_are_refused(tmp_path):
    storage = st.open_storage(f"sqlite:///{tmp_path / 'optuna.db'}")
    settings = {"fixed": ["scale=smoke"], "labels": {"method": "ours"}}
    search = st.open_search(storage, "s", "maximize", "random", 0, 5, settings)
    trial = search.ask()
    lr = trial.suggest_float("model.lr", 1e-5, 1e-2, log=True)
    st.retry(search, trial)
    assert st.trial_counts(search) == {"FAIL": 1, "WAITING": 1}
    assert search.ask().suggest_float("model.lr", 1e-5, 1e-2, log=True) == lr
    with pytest.raises(ConfigError, match="fixed: the search has \\['scale=smoke'\\], now \\['scale=small'\\]"):
        st.open_search(storage, "s", "maximize", "random", 0, 5, {**settings, "fixed": ["scale=small"]})


def test_the_sweep_splits_into_searches_jobs_and_fixed_overrides():
    from hydra.core.override_parser.overrides_parser import OverridesParser

    overrides = OverridesParser.create().parse_overrides(
        ["method=ours,max", "env=acrobot,antmaze", "seed=0", "scale=smoke", "env=antmaze,hand_block"])
    plan = make_plan(overrides, ["method"], OmegaConf.create({}))
    assert [s.labels for s in plan.searches] == [{"method": "ours"}, {"method": "max"}]
    assert [c.label for c in plan.combos] == ["antmaze", "hand_block"]  # the later (command line) value wins
    assert plan.fixed == ("seed=0", "scale=smoke")


def test_scores_are_normalised_against_the_reference_job():
    assert objective({"a": 0.5, "b": 0.9}, {"a": 0.0, "b": 0.8}, "gap")[0] == pytest.approx((0.5 + 0.5) / 2)
    assert objective({"a": 0.5}, {"a": 0.25}, "ratio")[0] == pytest.approx(2.0)
    assert objective({"a": 0.5}, {}, "none")[0] == 0.5
    with pytest.raises(ConfigError, match=r"hydra.sweeper.search.model.lr.low"):
        parse_space({"model.lr": {"low": 0, "high": 1e-2}})


@pytest.mark.parametrize("method,env,searched", [
    ("ours", "chain", {"model.lr"}),
    ("ours", "antmaze", {"model.lr", "sac.learning_rate"}),
    ("rnd", "antmaze", {"reward.lr", "sac.learning_rate"}),
    ("random", "chain", set()),
])
def test_a_key_is_searched_where_the_job_uses_it(method, env, searched):
    """conf/paper/lr_search.yaml's search space, read by each job's composed config."""
    from hydra import compose, initialize_config_dir

    from hx import config_dir

    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose(config_name="config", overrides=["paper=lr_search", f"env={env}", f"method={method}",
                                                       "scale=smoke"], return_hydra_config=True)
    assert cfg.hydra.sweeper.n_trials == 2 and cfg.hydra.sweeper.study_name == "lr_search-{search}-smoke"
    bounds = parse_space(OmegaConf.to_container(cfg.hydra.sweeper.search))
    assert {b.key for b in bounds if b.matters_for(cfg)} == searched
