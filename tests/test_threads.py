"""threads: torch's thread count comes from the config (default 1), is recorded, and makes runs repeat."""
from __future__ import annotations

import os

import pytest
from forked_cli import run_cli
from mlflow.tracking import MlflowClient
from store_template import seed_store


def chain_run(tmp_path, name: str, omp: str | None, *overrides: str, method: str = "ours") -> dict:
    """A chain smoke job of ``method`` with OMP_NUM_THREADS as given (None: unset); its metrics (every
    history) and its runtime params. A fresh interpreter (the variable is read when torch is imported),
    except where the value is the tests' own: then a child of tests/forked_cli.py's server, which
    imported torch under it."""
    where = tmp_path / name
    where.mkdir()
    uri = f"sqlite:///{seed_store(where / 'mlflow.db', cwd=where)}"
    env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env.update({"MLFLOW_TRACKING_URI": "", **({"OMP_NUM_THREADS": omp} if omp is not None else {})})
    proc = run_cli(["env=chain", f"method={method}", "scale=smoke", "seed=3",
                    # one episode of 19 steps, a refit after each: enough to repeat or not
                    "experiment.episodes=1", "env.n_states=10",
                    f"hydra.run.dir={where / 'run'}", f"tracking.uri={uri}", *overrides], cwd=where, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    client = MlflowClient(uri)
    (run,) = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
    histories = {key: [(m.step, m.value) for m in client.get_metric_history(run.info.run_id, key)]
                 for key in run.data.metrics}
    return {"metrics": histories, "params": run.data.params}


@pytest.mark.slow
def test_the_configured_thread_count_wins_over_the_environment_and_the_runs_repeat(tmp_path):
    # the tests' own setting (make test: 1, else unset), then another one, which torch would follow
    ours = chain_run(tmp_path, "tests_setting", os.environ.get("OMP_NUM_THREADS"))
    two = chain_run(tmp_path, "omp2", "2")
    assert ours["params"]["threads"] == "1"
    assert ours["params"]["runtime.torch_threads"] == two["params"]["runtime.torch_threads"] == "1"
    assert two["params"]["runtime.OMP_NUM_THREADS"] == "2"  # what the environment said, recorded beside
    assert ours["metrics"] == two["metrics"]  # every metric history, bit for bit
    # what threads=null leaves is set before any method's code runs (hx.run.lifecycle): random actions
    # say it at the cost of a run that fits no model
    default = chain_run(tmp_path, "torch_default", "2", "threads=null", method="random")
    assert default["params"]["runtime.torch_threads"] == "2"  # null leaves torch's own choice


def test_a_bad_thread_count_is_refused_with_its_key(compose_cfg):
    from hx.cli.validation import validate
    from hx.core.config import ConfigError

    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(["threads=0"]))
    assert "threads=0" in str(err.value) and ">= 1" in str(err.value)
