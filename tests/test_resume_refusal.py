"""A checkpoint made with another configuration is refused, and the message says what made the
difference: other overrides (then it gives the command that started the run), or the same overrides
under other code (then it names both commits), or neither (something outside the overrides)."""
from __future__ import annotations

import copy

import pytest
import torch
from store_template import seed_store

from hx.core.checkpoint import Resume
from hx.core.config import ConfigError
from hx.core.paths import hx_dir
from hx.core.rng_state import global_rng_state
from hx.run.provenance import write_run_files
from hx.run.resume import RUN_ID_FILE, begin, prepare

STARTED = ("env=chain", "method=ours", "scale=smoke")


@pytest.fixture(scope="module")
def composed_once():
    """The compositions this module asked for, each made once (four lists of overrides, asked ten times)."""
    return {}


@pytest.fixture
def compose_cfg(compose_cfg, composed_once):
    """conftest's compose_cfg, each distinct list of overrides composed once per module: a deep copy."""

    def _compose(overrides=()):
        key = tuple(overrides)
        if key not in composed_once:
            composed_once[key] = compose_cfg(key)
        return copy.deepcopy(composed_once[key])

    return _compose


def _checkpointed(tmp_path, compose_cfg, commit, overrides=STARTED, extra=()):
    """An output directory as a killed run leaves it: run id, run files, one checkpoint."""
    cfg = compose_cfg([*overrides, *extra])
    out = tmp_path / "run"
    resume = prepare(cfg, out, lambda run_id: None)
    begin(resume, cfg, "abc123", out, commit)
    write_run_files(hx_dir(out), cfg, list(overrides))
    resume.checkpoints.save(40, {**resume.checkpoints.header, "rng": global_rng_state(), "experiment": {}})
    assert (hx_dir(out) / RUN_ID_FILE).read_text() == "abc123"
    return out


def _refusal(cfg, out, overrides, commit) -> str:
    with pytest.raises(ConfigError) as info:
        prepare(cfg, out, lambda run_id: "RUNNING", overrides, commit)
    return str(info.value)


def test_other_overrides_get_the_command_that_started_the_run(tmp_path, compose_cfg):
    out = _checkpointed(tmp_path, compose_cfg, "c0ffee")
    now = (*STARTED, "seed=7")
    message = _refusal(compose_cfg(now), out, now, "c0ffee")
    assert "seed: checkpoint 0, now 7" in message
    assert f"It was started with: hx-run env=chain method=ours scale=smoke hydra.run.dir={out}" in message
    assert "code or its defaults changed" not in message


def test_the_same_overrides_under_other_code_name_both_commits(tmp_path, compose_cfg):
    # the checkpoint's run had another default (here: a config value the overrides did not set)
    out = _checkpointed(tmp_path, compose_cfg, "c0ffee", extra=("checkpoint.every=999", "seed=3"))
    cfg = compose_cfg(STARTED)
    message = _refusal(cfg, out, STARTED, "beef42")
    assert "seed: checkpoint 3, now 0" in message
    assert "the code or its defaults changed" in message
    assert "commit c0ffee" in message and "commit beef42" in message
    assert "It was started with" not in message  # rerunning the same command would not help


def test_the_same_overrides_and_commit_point_outside_the_overrides(tmp_path, compose_cfg):
    out = _checkpointed(tmp_path, compose_cfg, "c0ffee", extra=("seed=3",))
    message = _refusal(compose_cfg(STARTED), out, STARTED, "c0ffee")
    assert "at the same commit (c0ffee)" in message and "environment variable" in message


def test_a_checkpoint_without_a_commit_says_so(tmp_path, compose_cfg):
    out = _checkpointed(tmp_path, compose_cfg, "c0ffee", extra=("seed=3",))
    ckpt = next((hx_dir(out) / "checkpoints").glob("step-*.pt"))
    saved = torch.load(ckpt, weights_only=True)
    saved["state"].pop("commit")  # as checkpoints written before the commit was recorded
    torch.save(saved, ckpt)
    message = _refusal(compose_cfg(STARTED), out, STARTED, "beef42")
    assert "a commit the checkpoint does not record" in message and "commit beef42" in message


def test_the_same_configuration_resumes(tmp_path, compose_cfg):
    out = _checkpointed(tmp_path, compose_cfg, "c0ffee")
    resume = prepare(compose_cfg(STARTED), out, lambda run_id: "RUNNING", STARTED, "beef42")
    assert isinstance(resume, Resume) and resume.run_id == "abc123" and resume.step == 40


def test_each_resume_adds_its_commit_once(tmp_path):
    from mlflow.tracking import MlflowClient

    from hx.run.lifecycle import RESUMED_COMMITS_TAG, resumed_commits
    from hx.store import tracking

    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"  # an empty store: its making is not the question
    run = tracking.Run(uri, "hx", run_name="r", tags={"git_commit": "c0ffee"})
    for commit, expected in (("c0ffee", "c0ffee"), ("c0ffee", "c0ffee"), ("beef42", "c0ffee beef42")):
        reopened = tracking.Run(uri, "hx", run_name="r", tags={}, resume_run_id=run.run_id)  # as a resume does
        value = resumed_commits(reopened, commit)
        reopened.set_tag(RESUMED_COMMITS_TAG, value)
        assert value == expected
    assert MlflowClient(uri).get_run(run.run_id).data.tags[RESUMED_COMMITS_TAG] == "c0ffee beef42"
