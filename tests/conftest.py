"""Shared fixtures: compose configs from the real tree, run hx-run into a temporary MLflow store."""
from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from forked_cli import run_cli
from hydra import compose, initialize_config_dir
from store_template import seed_store

from hx import config_dir

REPO = Path(__file__).resolve().parents[1]

# A shell without job control starts a command put in the background (`make test &`, `nohup ... &`)
# with Ctrl-C ignored, and every process the tests start inherits that: the tests of Ctrl-C would
# then see jobs that cannot be interrupted. The suite runs with Ctrl-C as a terminal delivers it.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture
def compose_cfg():
    """compose_cfg(overrides) -> the composed config, as hx-run would see it (no hydra node)."""

    def _compose(overrides=()):
        with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
            return compose(config_name="config", overrides=list(overrides))

    return _compose


@pytest.fixture
def hx_run(tmp_path):
    """hx_run(*overrides, multirun=False) runs the real `hx-run` into tmp_path/mlflow.db (a copied empty
    store, tests/store_template.py, when the run must succeed; a refusal's test sees no store made), in a
    process of its own forked off a server that imported its libraries once (tests/forked_cli.py)."""
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"

    def _run(*overrides: str, multirun: bool = False, check: bool = True):
        if check and "dry_run=true" not in overrides:  # a run that must succeed opens the store anyway
            seed_store(tmp_path / "mlflow.db", cwd=tmp_path)
        args = ["-m", f"hydra.sweep.dir={tmp_path / 'multirun'}"] if multirun else [f"hydra.run.dir={tmp_path / 'run'}"]
        args += [f"tracking.uri={uri}", *overrides]
        env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1"}
        proc = run_cli(args, cwd=tmp_path, env=env, timeout=600)
        if check and proc.returncode != 0:
            raise AssertionError(f"hx-run failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
        return proc

    _run.uri = uri
    return _run


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """reference(case) -> the metrics of an uninterrupted run of a resume case (tests/resume_support.py),
    run once per test module."""
    from resume_support import CASES, _only_run, _run

    done: dict[str, dict] = {}

    def _reference(case: str) -> dict:
        if case not in done:
            tmp = tmp_path_factory.mktemp(f"reference-{case}")
            _run(tmp, "run", CASES[case])
            done[case] = _only_run(tmp)["metrics"]
        return done[case]

    return _reference


# The fast tier (`make test-fast`): every test but those that start real jobs. A test is slow when it
# uses a fixture that runs hx-run (or a sweep, a transfer, a server), lives in a module that does
# nothing else, or starts jobs its own way (a study runner, a launcher script) and says so with
# @pytest.mark.slow; everything else - units, compose-and-validate, statistics, exports - runs in the tier.
SLOW_FIXTURES = {"hx_run", "reference", "transfer", "chain_store", "quick", "server", "pg", "hx_server"}
SLOW_MODULES = {"test_resume_chain", "test_resume_acrobot", "test_resume_transfer", "test_server", "test_launchers",
                "test_notebooks", "test_explore_e2e", "test_explore_continuous_e2e", "test_concurrent_logging",
                "test_packaging", "test_results_api", "test_second_day", "test_diagnostics", "test_lr_search"}


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module is not None else ""
        if module in SLOW_MODULES or SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
