"""What hx-run says when the input is wrong or the user asks: one short message naming the key,
before anything is started or logged; a help page of the options a user picks."""
from __future__ import annotations

from pathlib import Path

import pytest
from forked_cli import run_cli

from hx import config_dir
from hx.cli.help import describe
from hx.run.resume import _diff


def _one_message(proc) -> str:
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    return proc.stderr


@pytest.mark.parametrize("overrides, expected", [
    (("sed=3",), "sed=3 is not allowed: the config has no key 'sed'; did you mean seed=3?"),
    (("tracking.ur=x",), "did you mean tracking.uri=x?"),
    (("policy.lef=rollouts",), "did you mean policy.leaf=rollouts?"),  # a key of the chosen option
    (("-m", "method=ours,max", "model.ensemble_siz=4"), "did you mean model.ensemble_size=4?"),
])
def test_a_misspelled_key_names_the_nearest_valid_one(hx_run, tmp_path, overrides, expected):
    err = _one_message(hx_run(*overrides, "scale=smoke", check=False))
    assert expected in err
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "run").exists()


def test_keys_of_the_chosen_options_pass_the_key_check(hx_run):
    proc = hx_run("env=chain", "policy=mcts", "policy.leaf=rollouts", "scale=smoke", "dry_run=true", check=False)
    assert proc.returncode == 0, proc.stderr


def test_an_unwritable_store_is_refused_in_one_line(hx_run, tmp_path):
    proc = hx_run("scale=smoke", "tracking.uri=sqlite:////proc/hx/mlflow.db", check=False)
    err = _one_message(proc)
    assert "tracking.uri='sqlite:////proc/hx/mlflow.db' is not allowed: cannot write /proc/hx/mlflow.db" in err
    (tmp_path / "store").mkdir()
    err = _one_message(hx_run("scale=smoke", f"tracking.uri=sqlite:///{tmp_path / 'store'}", check=False))
    assert "is a directory" in err


def test_a_method_that_cannot_run_on_an_env_is_named_as_the_method(hx_run):
    err = _one_message(hx_run("env=chain", "method=rnd", "scale=smoke", check=False))
    assert "method=rnd cannot run on env=chain (it uses policy=sac_reward)" in err
    # A policy the user typed is blamed as typed.
    err = _one_message(hx_run("env=chain", "policy=sac_reward", "scale=smoke", check=False))
    assert err.splitlines()[-1].startswith("policy='sac_reward' is not allowed")


def test_help_describes_each_option_in_one_line_and_hides_internal_groups(hx_run):
    out = hx_run("--help").stdout
    assert "family:" not in out and "scale_family" not in out
    conf = Path(config_dir())
    for option in ("ours", "max", "psne", "disagreement_diff"):
        line = describe(conf / "method" / f"{option}.yaml")
        assert line and "@package" not in line and len(line) <= 96
        assert f"  {option}" in out and line in out
    assert "Pathak et al. 2019" in describe(conf / "method" / "disagreement.yaml")  # "al." ends no sentence


def test_cfg_job_points_to_resolve(tmp_path):
    def cfg(*flags):
        done = run_cli(["--cfg", "job", *flags, "scale=smoke"], tmp_path, timeout=300)
        assert done.returncode == 0, done.stderr
        return done

    assert "add --resolve" in cfg().stderr
    assert "add --resolve" not in cfg("--resolve").stderr


def test_a_resume_may_change_settings_that_do_not_change_results():
    saved = {"seed": 0, "tracking": {"uri": "a", "retry_timeout_s": 300}, "checkpoint": {"every": 10, "keep": 2}}
    now = {"seed": 0, "tracking": {"uri": "a", "retry_timeout_s": 900}, "checkpoint": {"every": 50, "keep": 3}}
    assert _diff(saved, now) == []
    assert _diff(saved, {**now, "seed": 1}) == ["seed: checkpoint 0, now 1"]
