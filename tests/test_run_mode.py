"""hx-run reads Hydra's run mode from the command line (hx/cli/run_mode.py): true only while no config of
hx's tree sets ``hydra.mode``, which these tests check, and never where a user's configs could set it."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from hydra import initialize_config_dir
from hydra._internal.hydra import Hydra
from hydra.core.global_hydra import GlobalHydra

from hx import config_dir
from hx.cli.run_mode import command_line_mode, mode_is_the_command_lines

CONF = Path(config_dir())


def _package(text: str) -> str | None:
    for line in text.splitlines():
        if line.startswith("# @package"):
            return line.split()[-1]
    return None


def test_no_config_file_of_hx_sets_hydra_mode():
    checked = 0
    for path in sorted(CONF.rglob("*.yaml")):
        text = path.read_text()
        data = yaml.safe_load(text) or {}
        package = _package(text)
        if package == "hydra" or (package is None and path.parent == CONF / "hydra"):
            node = data  # the file is the hydra node itself
        elif package == "_global_" or path == CONF / "config.yaml":
            node = data.get("hydra") or {}
        else:
            continue  # packaged under its group: it cannot reach hydra.mode
        checked += 1
        assert "mode" not in node, f"{path.relative_to(CONF)} sets hydra.mode, which hx-run no longer composes for"
    assert checked >= 30  # config.yaml and the env, method, paper and scale presets


@pytest.mark.parametrize("overrides", [[], *[[f"paper={p.stem}"] for p in sorted((CONF / "paper").glob("*.yaml"))],
                                       ["hydra/launcher=slurm"], ["hydra/sweeper=hx_optuna"]])
def test_hydra_finds_no_mode_in_hx_s_tree_and_the_shortcut_answers_the_same(overrides):
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        hydra = GlobalHydra.instance().hydra
        assert hydra is not None
        assert hydra.get_mode(config_name="config", overrides=list(overrides)) is None  # Hydra's own answer
        with command_line_mode(overrides):
            assert hydra.get_mode(config_name="config", overrides=list(overrides)) is None


def test_the_shortcut_composes_nothing_and_hydra_s_method_comes_back(monkeypatch):
    original = Hydra.get_mode

    def refuse(*args, **kwargs):
        raise AssertionError("composed a config for hydra.mode")

    monkeypatch.setattr(Hydra, "compose_config", refuse)
    with command_line_mode(["env=chain", "seed=1"]):
        assert Hydra.get_mode is not original
        assert Hydra.get_mode(object(), "config", ["env=chain"]) is None  # type: ignore[arg-type]
    assert Hydra.get_mode is original
    with pytest.raises(RuntimeError), command_line_mode([]):
        raise RuntimeError("a job that fails")
    assert Hydra.get_mode is original


@pytest.mark.parametrize("args", [
    ["hydra.mode=MULTIRUN", "seed=0,1"], ["+hydra.mode=RUN"], ["++hydra.mode=MULTIRUN"],
    ["--config-dir=/elsewhere"], ["-cd", "/elsewhere"], ["--config-name=other"], ["-cn", "other"],
    ["--config-path", "other"], ["hydra.searchpath=[file:///my/conf]"],
])
def test_hydra_composes_for_the_mode_where_the_command_could_set_it(args):
    assert not mode_is_the_command_lines(args)
    with command_line_mode(args):
        assert Hydra.get_mode.__name__ == "get_mode"  # Hydra's own, untouched


def test_a_user_config_directory_in_hx_config_path_keeps_hydra_s_composition(tmp_path, monkeypatch):
    monkeypatch.setenv("HX_CONFIG_PATH", str(tmp_path))
    assert not mode_is_the_command_lines(["env=chain"])
    monkeypatch.delenv("HX_CONFIG_PATH")
    assert mode_is_the_command_lines(["env=chain", "-m", "seed=0,1"])
