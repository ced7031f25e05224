"""Issue 35, point 5: an addition (``+key=value``) is checked as a plain key is, before any run opens,
and no hint suggests a command that would fail. Run as a user runs hx-run (tests/conftest.py's hx_run)."""
from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient


def _refused(proc) -> list[str]:
    """The refusal's lines: exit 2, no traceback, hx's one message."""
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[0] == "hx-run: invalid configuration"
    return lines[1:]


@pytest.mark.parametrize("multirun, overrides, expected", [
    (False, ("method=disagreement", "+model.ensmble_size=4"),
     "+model.ensmble_size=4 is not allowed: nothing reads a new key 'ensmble_size' in model "
     "(hx.models.ensemble.Ensemble); did you mean model.ensemble_size=4?"),
    (False, ("method=disagreement", "+model.fit.stepz=3"),
     "+model.fit.stepz=3 is not allowed: nothing reads a new key 'stepz' in model.fit "
     "(hx.models.schedule.FitSchedule); did you mean model.fit.steps=3?"),
    (False, ("+sed=3",), "+sed=3 is not allowed: nothing reads a new key 'sed' in the top level; did you mean seed=3?"),
    (True, ("method=ours,disagreement", "+policy.agent.grad_clp=1,2"),  # a sweep: refused before its first job
     "+policy.agent.grad_clp=1,2 is not allowed: nothing reads a new key 'grad_clp' in policy.agent "
     "(hx.sb3.explore_sac.AgentTerms); did you mean policy.agent.grad_clip=1,2?"),
])
def test_an_addition_nothing_reads_is_refused_before_any_run(hx_run, tmp_path, multirun, overrides, expected):
    lines = _refused(hx_run("env=acrobot", *overrides, "scale=smoke", multirun=multirun, check=False))
    assert lines == [expected]
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "run").exists()
    assert not (tmp_path / "multirun").exists() and not (tmp_path / "outputs").exists()


def test_the_hint_for_a_misspelled_key_is_a_command_that_runs(hx_run, tmp_path):
    """``model.ensmble_size=4`` once hinted ``+model.ensmble_size=4``, which opened a run and failed with
    a TypeError: now the hint is the key that exists, and that command passes validation."""
    (line,) = _refused(hx_run("env=acrobot", "method=disagreement", "model.ensmble_size=4", "scale=smoke",
                              check=False))
    assert line == ("model.ensmble_size=4 is not allowed: the config has no key 'model.ensmble_size'; "
                    "did you mean model.ensemble_size=4?")
    assert "+" not in line
    hinted = line.rsplit("did you mean ", 1)[1].rstrip("?")
    proc = hx_run("env=acrobot", "method=disagreement", hinted, "scale=smoke", "dry_run=true", check=False)
    assert proc.returncode == 0, proc.stderr
    assert "ensemble_size" not in proc.stderr and not (tmp_path / "mlflow.db").exists()


def test_a_misspelled_key_is_never_hinted_as_a_mapping_nor_as_an_addition(hx_run):
    (line,) = _refused(hx_run("env=acrobot", "method=disagreement", "model.foo=1", "scale=smoke", check=False))
    assert line == "model.foo=1 is not allowed: the config has no key 'model.foo'; `hx-run --cfg job` lists every key"


def test_an_addition_the_class_takes_runs_and_reaches_it(hx_run, tmp_path):
    """The env's class takes ``render_mode`` and its yaml leaves it out: ``+env.render_mode=...``
    passes validation, runs, and the run's config records it. (The env is the question: random actions
    for 60 steps, the fewest its 50 warm-up steps allow.)"""
    hx_run("env=acrobot", "method=random", "+env.render_mode=rgb_array", "scale=smoke", "experiment.steps=60")
    (run,) = MlflowClient(hx_run.uri).search_runs(["1"])
    assert run.info.status == "FINISHED"
    assert run.data.params["env.render_mode"] == "rgb_array"
    assert "+env.render_mode=rgb_array" in run.data.tags["overrides"].split()
    assert "render_mode: rgb_array" in (tmp_path / "run" / "hx" / "config.yaml").read_text()
