"""Issue 25's last items, run as a user would: the trained model kept as ``model.pt`` and loaded back,
the notebook API (hx/api.py), hx-report counting one run per experiment and showing its scale, a
sweep's summary, and videos that say where they went (with no XDG_RUNTIME_DIR message)."""
from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest
import torch
from forked_cli import run_cli, run_module
from mlflow.tracking import MlflowClient
from store_template import seed_store

from hx import api
from hx.models.artifact import MODEL_FILE, load_learners, predict, save_learners


def _hx_run(tmp, *args: str, run_dir: str = "run") -> subprocess.CompletedProcess:
    seed_store(tmp / "mlflow.db")  # every call here logs a run
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1"}
    where = [f"hydra.sweep.dir={tmp / run_dir}"] if args and args[0] == "-m" else [f"hydra.run.dir={tmp / run_dir}"]
    return run_cli([*args, f"tracking.uri=sqlite:///{tmp / 'mlflow.db'}", *where], cwd=tmp, env=env, timeout=600)


def _report(tmp, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MLFLOW_TRACKING_URI": ""}
    return run_module("hx.analysis.report", [*args, "--uri", f"sqlite:///{tmp / 'mlflow.db'}"], cwd=tmp, env=env,
                      timeout=300)


def _hx_lines(text: str) -> list[str]:
    return [line[line.index("[hx]") :] for line in text.splitlines() if "[hx]" in line]


def _saved_model_matches(path) -> None:
    """The file's networks, rebuilt, give exactly what the run's final networks gave on its probe."""
    data = torch.load(path, weights_only=False)
    learners = load_learners(path, check=False)
    assert set(learners) == set(data["learners"])
    probe = data["probe"]
    for label, module in learners.items():
        saved = data["learners"][label]["state_dict"]
        assert module.state_dict().keys() == saved.keys()
        assert all(torch.equal(v, saved[k]) for k, v in module.state_dict().items())
        got = predict(module, probe["obs"], probe["act"], probe["next_obs"])
        assert torch.equal(got, probe["outputs"][label]), label


# ---- item 1: the trained model as a run artifact -------------------------------------------
def test_a_saved_model_loads_back_with_equal_parameters_and_predictions(tmp_path):
    """In process: the model a run ends with (here an ensemble fitted by hand) and its reload."""
    from omegaconf import OmegaConf

    from hx.core.config import build

    node = OmegaConf.create(
        {"_target_": "hx.models.ensemble.Ensemble", "ensemble_size": 3, "hidden_sizes": [8],
         "fit": {"steps": 5, "batch_size": 4}}
    )
    model = build(node, obs_dim=2, act_dim=1, device="cpu")
    obs, act = torch.randn(20, 2), torch.randn(20, 1)
    model.fit(obs, act, obs + act)
    path = save_learners(
        tmp_path / MODEL_FILE, {"model": (model, "model", node, {"obs_dim": 2, "act_dim": 1})}, (obs, act, obs + act)
    )
    loaded = load_learners(path)["model"]
    assert type(loaded) is type(model)
    assert all(
        torch.equal(a, b) for a, b in zip(model.state_dict().values(), loaded.state_dict().values(), strict=True)
    )
    x, a = torch.randn(7, 2), torch.randn(7, 1)
    assert torch.equal(model.sample().predict(x, a).next_obs, loaded.sample().predict(x, a).next_obs)
    assert save_learners(tmp_path / "none.pt", {}, (obs, act, obs)) is None and not (tmp_path / "none.pt").exists()


@pytest.fixture(scope="module")
def acrobot(tmp_path_factory):
    """An Acrobot exploration run of method=ours with a video, as hx-run runs it: (tmp, process, run).
    Its episodes are 50 steps (500 by default): the explore policy's video and hx-watch's episode,
    both rendered frame by frame, are that long."""
    tmp = tmp_path_factory.mktemp("acrobot")
    proc = _hx_run(tmp, "env=acrobot", "method=ours", "scale=smoke", "env.max_episode_steps=50",
                   "experiment.video=true")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (run,) = MlflowClient(f"sqlite:///{tmp / 'mlflow.db'}").search_runs(["1"])
    return tmp, proc, run


def test_an_acrobot_run_logs_its_generator_as_model_pt_that_loads_back(acrobot):
    tmp, proc, run = acrobot
    said = [line for line in _hx_lines(proc.stdout) if "saved as run artifacts" in line]
    assert len(said) == 1 and said[0].endswith("buffer, policy, model.pt (model) saved as run artifacts")
    client = MlflowClient(f"sqlite:///{tmp / 'mlflow.db'}")
    assert MODEL_FILE in {a.path for a in client.list_artifacts(run.info.run_id)}
    assert (tmp / "run" / "hx" / MODEL_FILE).is_file()
    _saved_model_matches(client.download_artifacts(run.info.run_id, MODEL_FILE, str(tmp)))
    model = api.load_model(run.info.run_id, f"sqlite:///{tmp / 'mlflow.db'}")
    assert type(model).__name__ == "Generator" and not model.training


def test_an_rnd_run_logs_its_networks(tmp_path):
    proc = _hx_run(tmp_path, "env=acrobot", "method=rnd", "scale=smoke")
    assert proc.returncode == 0, proc.stderr
    assert any(line.endswith("model.pt (rnd) saved as run artifacts") for line in _hx_lines(proc.stdout))
    _saved_model_matches(tmp_path / "run" / "hx" / MODEL_FILE)
    (run,) = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}").search_runs(["1"])
    rnd = api.load_model(run.info.run_id, f"sqlite:///{tmp_path / 'mlflow.db'}")
    assert type(rnd).__name__ == "RND"


# ---- item 5: videos --------------------------------------------------------------------------
def test_a_video_run_says_where_its_video_went_and_prints_no_xdg_message(acrobot):
    tmp, proc, run = acrobot
    assert "XDG_RUNTIME_DIR" not in proc.stdout + proc.stderr
    said = [line for line in _hx_lines(proc.stdout) if line.startswith("[hx] video")]
    path = tmp / "run" / "hx" / "video" / "explore" / "explore-episode-0.mp4"
    assert len(said) == 1 and said[0].startswith("[hx] video of the explore policy ("), said
    assert said[0].endswith(f" frames) saved to {path}, logged as run artifact video/explore-episode-0.mp4")
    assert path.is_file() and path.stat().st_size > 0
    client = MlflowClient(f"sqlite:///{tmp / 'mlflow.db'}")
    assert [a.path for a in client.list_artifacts(run.info.run_id, "video")] == ["video/explore-episode-0.mp4"]


def test_hx_watch_with_a_video_prints_no_xdg_message(acrobot):
    tmp, _, run = acrobot
    env = {**os.environ, "MLFLOW_TRACKING_URI": ""}
    env.pop("SDL_VIDEODRIVER", None)
    # forked off the tests' server, which has imported neither pygame nor anything that sets up a display
    proc = run_module("hx.cli.watch", [run.info.run_id, "--episodes", "1", "--video", str(tmp / "w.mp4"),
                                       "--uri", f"sqlite:///{tmp / 'mlflow.db'}"], cwd=tmp, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "XDG_RUNTIME_DIR" not in proc.stdout + proc.stderr and (tmp / "w.mp4").is_file()


# ---- item 2: the Python API ----------------------------------------------------------------
def test_the_api_runs_loads_and_reads_a_run(acrobot, tmp_path, capsys):
    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"  # what api.run does, not how MLflow makes a store
    chain = ["env=chain", "method=ours", "scale=smoke", "env.n_states=10"]  # 19-step episodes: api.run is the question
    run_id = api.run(chain, tracking_uri=uri, run_dir=tmp_path / "run", cwd=tmp_path)
    out = capsys.readouterr().out
    assert "[hx] done in" in out  # hx-run's own lines, printed as they come
    client = MlflowClient(uri)
    (run,) = client.search_runs(["1"])
    assert run.info.run_id == run_id and run.info.status == "FINISHED"
    # the same directory again: hx-run reports the finished run and runs nothing
    assert (
        api.run(
            chain,
            tracking_uri=uri,
            run_dir=tmp_path / "run",
            cwd=tmp_path,
            quiet=True,
        )
        == run_id
    )
    assert len(client.search_runs(["1"])) == 1 and not capsys.readouterr().out
    with pytest.raises(api.RunFailed) as failed:
        api.run(["method=ours_"], tracking_uri=uri, cwd=tmp_path, quiet=True)
    assert failed.value.returncode == 2 and "did you mean" in failed.value.output.lower()
    assert not (tmp_path / "outputs").exists()

    model = api.load_model(run_id, uri)
    assert type(model).__name__ == "Generator"
    with pytest.raises(FileNotFoundError, match=r"logged no task_policy.zip or policy.zip"):
        api.load_policy(run_id, uri)  # MCTS has no weights
    steps, values = api.curves(run_id, "transitions_explored", uri)
    assert steps.tolist() == [1, 2] and values.shape == (2,) and 0 < values[0] <= values[1] <= 1
    (row,) = api.load_runs(uri)
    assert row["run_id"] == run_id and row["scale"] == "smoke" and row["method"] == "ours"
    assert row["final_transitions_explored"] == values[-1]
    assert api.load_config(run_id, uri).env.name == "chain"

    tmp, _, acro = acrobot  # the Acrobot policy, in its env
    acro_uri = f"sqlite:///{tmp / 'mlflow.db'}"
    agent = api.load_policy(acro.info.run_id, acro_uri)
    env = api.make_env(acro.info.run_id, acro_uri)
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs, deterministic=True)
    assert env.action_space.contains(np.asarray(action, dtype=env.action_space.dtype))
    env.close()


# ---- item 3: hx-report counts one run per experiment and shows its scale --------------------
def test_hx_report_drops_a_duplicate_run_says_so_and_filters_by_scale(tmp_path):
    for where in ("a", "b"):  # the same command twice, into two output directories
        proc = _hx_run(tmp_path, "method=random", "scale=smoke", run_dir=where)
        assert proc.returncode == 0, proc.stderr
    assert _hx_run(tmp_path, "method=random", "scale=smoke", "rerun=true", run_dir="a").returncode == 0
    assert len(MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}").search_runs(["1"])) == 3

    proc = _report(tmp_path, "chain", "--out", str(tmp_path / "rep"))
    assert proc.returncode == 0, proc.stderr
    row = [line for line in proc.stdout.splitlines() if line.startswith("random")]
    assert len(row) == 1 and row[0].split()[1] == "1", proc.stdout  # seeds: 1, not 3
    dropped = [line.strip() for line in proc.stdout.splitlines() if "duplicate run(s) dropped" in line]
    assert len(dropped) == 1 and dropped[0].startswith(
        "One run counted per (method, env, seed, scale and every other override): 2 duplicate run(s) dropped"
    )
    assert "Runs at scale=smoke." in proc.stdout
    assert "2 duplicate run(s) dropped" in (tmp_path / "rep" / "chain.md").read_text()

    assert _report(tmp_path, "chain", "--scale", "smoke", "--no-log", "--out", str(tmp_path / "r2")).returncode == 0
    other = _report(tmp_path, "chain", "--scale", "paper", "--out", str(tmp_path / "r3"))
    assert other.returncode == 1 and not (tmp_path / "r3").exists()
    assert other.stderr.strip().splitlines() == [
        "hx-report: none of every run with kind=explore, env=chain (no chain sweep in the store) (3 runs) is at "
        "scale=paper; their scales: smoke"
    ]


# ---- item 4: a sweep ends with its summary --------------------------------------------------
def test_a_sweep_ends_with_the_table_hx_report_prints_for_it_logged_on_its_parent(tmp_path):
    proc = _hx_run(tmp_path, "-m", "method=random", "seed=0,1", "scale=smoke", run_dir="sweep")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert "The chain: episodes to full coverage" in lines
    (row,) = [line for line in lines if line.startswith("random")]
    assert row.split()[1] == "2"
    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    (parent,) = client.search_runs(["1"], "tags.`hx.sweep` = 'true'")
    said = [line for line in _hx_lines(proc.stdout) if "summary" in line]
    assert said == [
        f"[hx] the sweep's summary above is `hx-report chain --parent {parent.info.run_id} --uri "
        f"sqlite:///{tmp_path / 'mlflow.db'}`"
    ]
    logged = {a.path for a in client.list_artifacts(parent.info.run_id, "report/chain")}
    assert logged == {"report/chain/chain.md", "report/chain/chain.csv", "report/chain/chain.png"}
    assert parent.info.status == "FINISHED"
    assert sorted(p.name for p in (tmp_path / "sweep" / "report" / "chain").iterdir()) == [
        "chain.csv",
        "chain.md",
        "chain.png",
    ]
