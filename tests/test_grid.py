"""A second finite env (hx.envs.grid, ``env=grid``) runs the discrete explore loop as the chain does:
the env class and conf/env/grid.yaml are all it takes (hx.envs.finite is the contract)."""
from __future__ import annotations

import ast
from pathlib import Path

import gymnasium
import mlflow
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from mlflow.tracking import MlflowClient

from hx.cli.validation import validate
from hx.core.config import ConfigError
from hx.envs import GRID_ID
from hx.envs.coverage import TabularCoverage
from hx.envs.finite import FiniteEnv, episode_horizon
from hx.envs.grid import MOVES, GridEnv

EXPERIMENTS = Path(__file__).resolve().parents[1] / "hx" / "experiments"


def test_transition_table_is_what_step_does_and_moves_are_permuted_per_cell():
    env = GridEnv(width=4, height=3, layout_seed=2)
    table = env.transition_table()  # (12, 4)
    assert table.shape == (12, 4) and env.moves.shape == (12, 4)
    assert all(sorted(row) == [0, 1, 2, 3] for row in env.moves)  # each cell: a permutation of the moves
    assert len({tuple(row) for row in env.moves}) > 1
    for s in range(12):
        x, y = s % 4, s // 4
        for a in range(4):
            dx, dy = MOVES[env.moves[s, a]]
            assert table[s, a] == min(max(y + dy, 0), 2) * 4 + min(max(x + dx, 0), 3)
            env.reset(seed=0)
            env._state = s
            _, _, _, _, info = env.step(a)
            assert info["state"] == table[s, a]
    np.testing.assert_array_equal(GridEnv(width=4, height=3, layout_seed=2).moves, env.moves)


def test_it_is_a_finite_env_with_one_hot_states_a_horizon_and_a_coverage_metric():
    env = gymnasium.make(GRID_ID, width=3, height=2)
    grid = env.unwrapped
    assert isinstance(grid, FiniteEnv) and grid.n_states == 6
    assert episode_horizon(env) == grid.horizon == 10  # 2 * (width + height)
    assert GridEnv(episode_length=4).horizon == 4
    np.testing.assert_array_equal(grid.observations(), np.eye(6, dtype=np.float32))
    obs, info = env.reset(seed=0)
    assert info == {"state": 0} and grid.state_of(obs) == 0 == grid.state_in(obs, {})
    coverage = grid.coverage()
    assert isinstance(coverage, TabularCoverage) and coverage.transition_counts.shape == (6, 4)
    for t in range(1, 11):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert grid.state_in(obs, info) == grid.state_of(obs) == info["state"]
        assert not terminated and truncated == (t == 10)
        assert reward == (1.0 if info["state"] == 5 else 0.0)
    check_env(GridEnv())


@pytest.mark.parametrize(
    "kwargs, name",
    [({"width": 1}, "width"), ({"height": 0}, "height"), ({"episode_length": 0}, "episode_length"),
     ({"layout_seed": -1}, "layout_seed")],
)
def test_invalid_arguments_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        GridEnv(**kwargs)


@pytest.mark.parametrize("scale", ["paper", "small", "smoke"])
def test_every_method_composes_and_validates_on_the_grid_or_says_why_not(compose_cfg, scale):
    methods = sorted(p.stem for p in (EXPERIMENTS.parents[1] / "conf" / "method").glob("*.yaml"))
    for method in methods:
        cfg = compose_cfg(["env=grid", f"method={method}", f"scale={scale}"])
        if method in ("rnd", "rnd_bonus", "sac", "psne", "disagreement_diff", "icm"):  # as on the chain
            with pytest.raises(ConfigError, match="env=grid"):
                validate(cfg)
            continue
        validate(cfg)
        assert cfg.experiment._target_ == "hx.experiments.explore_discrete.ExploreDiscrete"  # the family's loop


def test_a_discrete_env_whose_class_is_not_a_finite_env_is_refused(compose_cfg):
    cfg = compose_cfg(["env=acrobot", "family=discrete", "method=random", "scale=smoke"])
    with pytest.raises(ConfigError, match=r"env.id='hx/Acrobot-v0' .*hx.envs.finite.FiniteEnv"):
        validate(cfg)


def test_the_experiments_never_name_a_finite_env():
    """The discrete loop reads the env only through hx.envs.finite: no module under hx/experiments
    imports the chain's or the grid's module or class."""
    for path in EXPERIMENTS.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                names = {node.module or "", *(alias.name for alias in node.names)}
                assert not names & {"hx.envs.chain", "hx.envs.grid", "ChainEnv", "GridEnv", "ChainCoverage"}, path


@pytest.mark.parametrize("method", ["ours", "max"])
def test_ours_and_max_explore_the_grid_at_smoke_scale(hx_run, method):
    # A 3x3 grid: episodes of 12 steps, two of them too few to try its 36 transitions (so both are logged).
    hx_run("env=grid", "env.width=3", "env.height=3", f"method={method}", "scale=smoke", "seed=1")
    mlflow.set_tracking_uri(hx_run.uri)
    (run,) = mlflow.search_runs(experiment_names=["hx"], output_format="list")
    assert run.info.status == "FINISHED" and run.data.tags["env"] == "grid"
    client = MlflowClient(hx_run.uri)
    history = client.get_metric_history(run.info.run_id, "transitions_explored")
    assert [m.step for m in history] == [1, 2]
    values = [m.value for m in history]
    assert 0 < values[0] <= values[1] <= 1
    assert 0 < run.data.metrics["final_states_visited"] <= 1
    assert np.isfinite(run.data.metrics["model_loss"])
    artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"coverage.png", "visits.png"} <= artifacts
