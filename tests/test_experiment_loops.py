"""Experiments reachable by reading: each loop's class is named by a config of the loops' group, the
env family names experiment=explore's loop as docs/architecture.md's table shows, and the paper's
sweep presets live in a group of their own (``paper``), apart from the loops."""
from __future__ import annotations

import importlib
import re
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from hx import config_dir
from hx.cli.overrides import unknown_key_message
from hx.experiments.base import Experiment
from hx.experiments.explore import Explore
from hx.run.job import Job

CONF = Path(config_dir())
ARCHITECTURE = (Path(__file__).parents[1] / "docs" / "architecture.md").read_text()
LOOPS = sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))
PRESETS = sorted(p.stem for p in (CONF / "paper").glob("*.yaml"))
FAMILIES = sorted(p.stem for p in (CONF / "family").glob("*.yaml"))


def _compose(overrides: list[str]):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose(config_name="config", overrides=overrides, return_hydra_config=True)


def _class(path: str) -> type:
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _table_rows(heading: str) -> list[list[str]]:
    """The rows of the first table under ``## heading`` in docs/architecture.md, cells stripped of backticks."""
    section = ARCHITECTURE.split(f"## {heading}\n", 1)[1].split("\n## ", 1)[0]
    lines = [line for line in section.splitlines() if line.startswith("|")][2:]  # past the header and rule
    return [[cell.strip().strip("`") for cell in line.strip("|").split("|")] for line in lines]


@pytest.mark.parametrize("family", FAMILIES)
def test_each_family_names_its_explore_loop_and_the_docs_table_shows_it(family):
    path = OmegaConf.load(CONF / "family" / f"{family}.yaml").explore
    cls = _class(path)
    assert issubclass(cls, Explore)
    module_file = "hx/" + cls.__module__.removeprefix("hx.").replace(".", "/") + ".py"
    rows = [r for r in _table_rows("How an experiment runs") if r[0] == "explore" and r[1].startswith(family)]
    assert len(rows) == 1, f"docs/architecture.md has no single explore row for family {family}: {rows}"
    assert rows[0][2] == cls.__name__ and rows[0][3] == module_file, rows[0]
    # what the docs say its run calls is defined in that file
    called = re.findall(r"^(\w+)", rows[0][4])[0]
    assert callable(getattr(importlib.import_module(cls.__module__), called)), called


@pytest.mark.parametrize("env, family", [("chain", "discrete"), ("grid", "discrete"), ("acrobot", "continuous")])
def test_experiment_explore_gets_the_loop_its_env_family_names(env, family):
    cfg = _compose([f"env={env}"])
    assert cfg.env.family == family
    assert cfg.experiment._target_ == OmegaConf.load(CONF / "family" / f"{family}.yaml").explore


def test_the_loops_group_holds_loops_only_and_each_is_in_the_docs_table():
    assert LOOPS == ["explore", "transfer"]
    documented = {row[0] for row in _table_rows("How an experiment runs")}
    for name in LOOPS:
        cfg = _compose([f"experiment={name}", "env=acrobot"])
        assert issubclass(_class(cfg.experiment._target_), Experiment)
        assert not cfg.hydra.sweeper.get("params"), f"conf/experiment/{name}.yaml sets a sweep grid"
        assert "sweep" not in cfg.experiment
        assert name in documented


@pytest.mark.parametrize("name", ["explore_continuous", "explore_discrete", "transfer"])
def test_a_loops_module_has_no_run_function_behind_its_class(name):
    module = importlib.import_module(f"hx.experiments.{name}")
    assert not hasattr(module, "run"), f"hx.experiments.{name}.run hides the loop behind the class's run"


def test_the_paper_presets_are_a_group_apart_each_picking_a_loop_and_a_grid():
    assert set(PRESETS) == {"chain", "table1", "table2", "extended_disagreement", "rnd_psne",
                            "rnd_psne_antmaze", "lr_search"}
    assert "paper" not in _compose([])  # the group adds no key of its own to a run's config (its params)
    for name in PRESETS:
        cfg = _compose([f"paper={name}"])
        assert cfg.experiment.sweep == name  # the sweep parent run's name
        assert cfg.hydra.sweeper.params, f"paper={name} sets no grid"
        assert cfg.hydra.runtime.choices.experiment in LOOPS
    assert _compose(["paper=table1"]).hydra.runtime.choices.experiment == "transfer"
    assert _compose(["paper=chain", "env=halfcheetah"]).hydra.runtime.choices.experiment == "explore"  # over the env's
    assert _compose(["paper=table1", "experiment=explore"]).hydra.runtime.choices.experiment == "explore"  # typed wins


@pytest.mark.parametrize("name", ["table1", "chain", "lr_search"])
def test_a_preset_named_as_an_experiment_is_refused_with_the_new_form(name):
    message = unknown_key_message([f"experiment={name}", "scale=smoke"], CONF)
    assert message is not None and message.startswith(f"experiment={name} is not allowed")
    assert f"run it with: hx-run -m paper={name}" in message and "experiment: explore, transfer" in message
    assert unknown_key_message(["experiment=tranfer"], CONF).endswith("(experiment: explore, transfer)")
    assert "did you mean experiment=transfer?" in unknown_key_message(["experiment=tranfer"], CONF)


def test_a_paper_preset_is_neither_in_a_jobs_run_name_nor_a_choice_when_unpicked(tmp_path):
    """A sweep job of paper=table1 is named as the same job typed by hand (its parent run names the
    preset), and a job without a preset records no paper choice (its tags are those of before)."""
    job = Job(tmp_path, tmp_path, overrides=("paper=table1", "env=halfcheetah", "method=ours", "reward=jsd"),
              choices={"paper": "table1", "env": "halfcheetah", "method": "ours", "reward": "jsd"})
    assert job.departures() == ["reward=jsd"]

    from hydra.core.hydra_config import HydraConfig
    from omegaconf import open_dict

    for overrides, paper in (([], None), (["paper=chain"], "chain")):
        cfg = _compose(["env=chain", *overrides])
        with open_dict(cfg):
            cfg.hydra.runtime.output_dir = str(tmp_path)
        HydraConfig.instance().set_config(cfg)
        try:
            choices = Job.current().choices
        finally:
            HydraConfig.instance().cfg = None
        assert choices.get("paper") == paper and choices["experiment"] == "explore"
        assert ("paper" in choices) == (paper is not None)  # no choice.paper tag on a run without a preset
