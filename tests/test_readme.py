"""The README is a guide: short, and every command in it names things that exist and passes
hx-run's start-up validation."""
from __future__ import annotations

import os
import re
import shlex
from pathlib import Path

import pytest

from hx.analysis.report import parser as report_parser

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text()
CONF = REPO / "conf"
# Launcher presets that come from the Hydra plugins themselves, not from conf/hydra/launcher/.
PLUGIN_LAUNCHERS = {"basic", "joblib", "ray", "submitit_local", "submitit_slurm"}


def _code_lines() -> list[str]:
    blocks = re.findall(r"```bash\n(.*?)```", README, flags=re.S)
    return [line.split(" #")[0].strip() for block in blocks for line in block.splitlines() if line.strip()]


def _hx_run_overrides() -> list[list[str]]:
    """Each `hx-run` (or launchers/*.sh) line of the README as compose overrides, sweeps at their first value."""
    commands = []
    for line in _code_lines():
        if "<" in line or "..." in line or "--help" in line:
            continue
        words = shlex.split(line)
        if words[0].endswith("hx-run"):
            overrides = words[1:]
        elif words[0].startswith("launchers/") and words[0] != "launchers/rnd_psne.sh":
            overrides = [f"paper={Path(words[0]).stem}", *words[1:]]
        else:
            continue
        overrides = [o for o in overrides if not o.startswith("-") and o not in ("job", "hydra")]
        # a sweep: its first value; hydra's own keys are checked by test_config_groups_named_exist
        overrides = [o.split(",")[0] for o in overrides if not o.startswith("hydra")]
        commands.append(_sweep_grid(overrides) + overrides)
    return commands


def _sweep_grid(overrides: list[str]) -> list[str]:
    """The first job of a paper=<sweep>'s own grid (hydra.sweeper.params), less what is overridden."""
    from omegaconf import OmegaConf

    names = [o.split("=", 1)[1] for o in overrides if o.startswith("paper=")]
    if not names:
        return []
    params = OmegaConf.select(OmegaConf.load(CONF / "paper" / f"{names[0]}.yaml"), "hydra.sweeper.params") or {}
    given = {o.split("=", 1)[0] for o in overrides}
    return [f"{key}={str(value).split(',')[0]}" for key, value in params.items() if key not in given]


def test_readme_is_short_and_starts_with_the_two_commands():
    assert len(README.splitlines()) < 260  # a guide; measurements and notes live in docs/
    quickstart = re.search(r"## Quickstart\n\n```bash\n(.*?)```", README, flags=re.S).group(1)
    assert [line.split("#")[0].strip() for line in quickstart.splitlines()] == ["make run", "make test"]


def test_config_groups_named_exist():
    groups = "env|method|model|reward|policy|experiment|paper|scale|sac"
    for group, value in re.findall(rf"\b({groups})=([a-z_0-9,]+)", README):
        for name in set(value.split(",")) - {"nope"}:  # method=nope: the README's example of bad input
            assert (CONF / group / f"{name}.yaml").exists(), f"README names {group}={name}"
    for name in re.findall(r"hydra/launcher=([a-z_]+)", README):
        assert name in PLUGIN_LAUNCHERS or (CONF / "hydra" / "launcher" / f"{name}.yaml").exists(), name


def test_scripts_targets_links_and_reports_named_exist():
    for script in set(re.findall(r"launchers/[a-z_0-9]+\.sh", README)):
        assert os.access(REPO / script, os.X_OK), script
    targets = set(re.findall(r"^([a-z-]+):", (REPO / "Makefile").read_text(), flags=re.M))
    assert set(re.findall(r"`make ([a-z-]+)", README)) <= targets
    for link in re.findall(r"\]\(([^)#]+)\)", README):
        if "://" not in link:
            assert (REPO / link).exists(), link
    commands = set(report_parser()._subparsers._group_actions[0].choices)
    assert set(re.findall(r"hx-report ([a-z0-9]+)", README)) <= commands


def test_the_first_ten_minutes_come_first_with_a_measured_time_per_step_and_no_checkout_paths():
    assert README.index("## The first ten minutes") < README.index("## A short tour")
    section = README.split("## The first ten minutes", 1)[1].split("\n## ", 1)[0]
    rows = [line.split("|")[1:-1] for line in section.splitlines() if line.startswith("| ") and "---" not in line]
    steps = {cells[0].strip(): cells[2] for cells in rows[1:]}  # the header row aside
    assert set(steps) == {"install", "a run", "the UI", "a report"}
    assert all(re.search(r"\d+(\.\d+)? (s|min)\b", took) for took in steps.values()), steps
    # once the venv is active every command works from any directory: none names the checkout's .venv/bin
    assert not [line for line in _code_lines() if line.startswith(".venv/")]
    assert "source .venv/bin/activate" in section and "mlartifacts/" in section


@pytest.mark.parametrize("overrides", _hx_run_overrides(), ids=" ".join)
def test_every_hx_run_command_composes_and_validates(compose_cfg, overrides):
    import importlib.util

    from hx.cli.validation import validate

    if "experiment.video=true" in overrides and importlib.util.find_spec("moviepy") is None:
        pytest.skip("moviepy is not installed (hx[video]; make install includes it)")
    validate(compose_cfg(overrides))  # what hx-run checks before any compute
