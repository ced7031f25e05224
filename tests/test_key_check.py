"""The command line's keys checked by Hydra's own composition of a job (hx.cli.overrides): a job that
composes pays for one composition, and a key the tree lacks gets the same message as the check that
composes first (a sweep's, an addition's)."""
from __future__ import annotations

from pathlib import Path

import pytest
from hydra import initialize_config_dir
from hydra._internal.hydra import Hydra
from hydra.core.global_hydra import GlobalHydra
from hydra.errors import ConfigCompositionException
from hydra.types import RunMode

from hx import config_dir
from hx.cli.overrides import CommandLineKeys, checked_if_composition_fails, unknown_key_message

CONF = Path(config_dir())
ORIGINAL_COMPOSE = Hydra.compose_config
BAD = [["sed=3"], ["tracking.ur=x"], ["env=chain", "env.n_state=5"], ["policy=mcts", "policy.lef=rollouts"],
       ["method=ours", "modle.lr=0.1"], ["experiment.episodez=2", "env=chain"]]


@pytest.fixture(scope="module")
def eager():
    """{command line: the message of the check that composes before Hydra starts} for every BAD one
    (composed here, before a test's Hydra is initialized: Hydra's compose API needs it uninitialized)."""
    return {tuple(args): unknown_key_message(args, CONF) for args in BAD}


@pytest.fixture
def hydra_instance(monkeypatch):
    """The Hydra object hx-run's job composes with (hx's tree), and a count of its compositions."""
    calls: list[list[str]] = []
    original = Hydra.compose_config

    def counted(self, config_name, overrides, *args, **kwargs):
        calls.append(list(overrides))
        return original(self, config_name, overrides, *args, **kwargs)

    monkeypatch.setattr(Hydra, "compose_config", counted)
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        yield GlobalHydra.instance().hydra, calls


def test_the_command_lines_that_need_the_composed_config_are_told_apart():
    assert not CommandLineKeys(["seed=3", "tracking.uri=x", "env=chain"], CONF).needs_composition  # config.yaml's
    assert CommandLineKeys(["env.n_states=5"], CONF).needs_composition
    assert CommandLineKeys(["+model.prior_scale=2"], CONF).needs_composition
    keys = CommandLineKeys(["method=ourz", "env.n_states=5"], CONF)
    assert keys.problem is not None and "did you mean method=ours?" in keys.problem  # found without composing


def test_only_one_job_of_hx_s_own_tree_leaves_its_keys_to_hydra_s_composition(tmp_path, monkeypatch):
    monkeypatch.delenv("HX_CONFIG_PATH", raising=False)
    assert CommandLineKeys(["env.n_states=5"], CONF).by_hydra
    assert CommandLineKeys(["seed=3"], CONF).by_hydra
    for args in (["-m", "env.n_states=5,6"], ["--multirun", "seed=0,1"], ["+model.prior_scale=2"],
                 ["-cd", str(tmp_path), "env.n_states=5"], [f"hydra.searchpath=[file://{tmp_path}]", "seed=3"]):
        keys = CommandLineKeys(args, CONF)
        assert not keys.by_hydra, args
        with checked_if_composition_fails(keys):  # changes nothing: every key was checked before Hydra
            assert Hydra.compose_config is ORIGINAL_COMPOSE
    monkeypatch.setenv("HX_CONFIG_PATH", str(tmp_path))
    assert not CommandLineKeys(["env.n_states=5"], CONF).by_hydra
    # before Hydra: a sweep's missing key is named at once, a single job's is left to the composition
    assert "did you mean env.n_states=5?" in CommandLineKeys(["-m", "env.n_statez=5"], CONF).before_hydra()
    monkeypatch.delenv("HX_CONFIG_PATH")
    assert CommandLineKeys(["env.n_statez=5"], CONF).before_hydra() is None


def test_a_job_that_composes_is_composed_once(hydra_instance):
    hydra, calls = hydra_instance
    args = ["env=chain", "env.n_states=5", "experiment.episodes=2", "scale=smoke"]
    with checked_if_composition_fails(CommandLineKeys(args, CONF)):
        cfg = hydra.compose_config(config_name="config", overrides=args, run_mode=RunMode.RUN)
    assert cfg.env.n_states == 5 and cfg.experiment.episodes == 2
    assert calls == [args]


@pytest.mark.parametrize("args", BAD, ids=lambda a: a[-1].split("=")[0] if a[-1].count(".") else a[0].split("=")[0])
def test_a_missing_key_gets_the_message_of_the_check_that_composes_first(eager, hydra_instance, capsys, args):
    hydra, calls = hydra_instance
    expected = eager[tuple(args)]
    assert expected is not None and "is not allowed" in expected
    with checked_if_composition_fails(CommandLineKeys(args, CONF)), pytest.raises(SystemExit) as stop:
        hydra.compose_config(config_name="config", overrides=args, run_mode=RunMode.RUN)
    assert stop.value.code == 2
    assert capsys.readouterr().err == f"hx-run: invalid configuration\n{expected}\n"
    choices = [a for a in args if a.split("=")[0] in {"env", "policy", "method"}]
    assert calls == [args, choices]  # the job's composition, then the choices' for the message


def test_a_failure_the_keys_do_not_explain_is_hydras_and_the_method_is_restored(hydra_instance):
    hydra, calls = hydra_instance
    counted = Hydra.compose_config
    args = ["~seed", "~seed"]  # deletions are Hydra's: the second finds nothing to delete
    with checked_if_composition_fails(CommandLineKeys(args, CONF)), pytest.raises(ConfigCompositionException):
        hydra.compose_config(config_name="config", overrides=args, run_mode=RunMode.RUN)
    assert calls == [args]  # no key to name: nothing composed for a message
    assert Hydra.compose_config is counted
