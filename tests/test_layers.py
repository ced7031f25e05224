"""Every import of every module of hx (and of hydra_plugins) against the layer table of
docs/architecture.md, the one place the layers are written down: each row names a layer, its
modules and the layers it may import. Imports inside functions and under TYPE_CHECKING count."""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"
SECTION = "## Layers and what each may import"
#: Whatever the table says, these never import those (issue 24): a planner knows nothing of runs.
NEVER = {"hx.policies": ("hx.run", "hx.store", "hx.cli"), "hx.models": ("hx.run", "hx.store", "hx.cli"),
         "hx.rewards": ("hx.run", "hx.store", "hx.cli"), "hx.envs": ("hx.run", "hx.store", "hx.cli"),
         "hx.sb3": ("hx.run", "hx.store", "hx.cli")}
#: The packages that may import Stable-Baselines3 (issue 36): the adapter, and the task agents, SAC subclasses.
SB3_IMPORTERS = ("hx.sb3", "hx.task_agents")


@dataclass(frozen=True)
class Layer:
    name: str
    modules: tuple[str, ...]
    may_import: frozenset[str]


def parse_table(text: str) -> list[Layer]:
    """The table's rows, top (entry points) to bottom (the core). ``may import`` is a list of layer
    names, "every layer below", or "—" (nothing); a layer may name only layers below it."""
    section = text.split(SECTION, 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")][2:]  # past the header and |---|
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows]
    names = [c[0] for c in cells]
    layers = []
    for i, (name, modules, _what, may) in enumerate(cells):
        below = names[i + 1:]
        if may == "every layer below":
            allowed = set(below)
        elif may == "—":
            allowed = set()
        else:
            allowed = {m.strip() for m in may.split(",")}
            wrong = allowed - set(below)
            assert not wrong, f"layer {name!r} may import {sorted(wrong)}, which are not layers below it"
        layers.append(Layer(name, tuple(re.findall(r"`([\w.]+)`", modules)), frozenset(allowed)))
    return layers


def layer_of(module: str, layers: list[Layer]) -> Layer | None:
    """The row naming ``module`` or its nearest package (the root ``hx`` belongs to its row alone)."""
    best, length = None, -1
    for layer in layers:
        for name in layer.modules:
            if (module == name or (name != "hx" and module.startswith(name + "."))) and len(name) > length:
                best, length = layer, len(name)
    return best


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(source: str, module: str, is_package: bool) -> list[tuple[str, int]]:
    """(imported hx module, line) for every import in ``source``, at any depth; ``from hx import x``
    names the module ``hx.x`` when there is one, else the package ``hx``."""
    package = module if is_package else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                is_module = (ROOT / Path(*sub.split("."))).is_dir() or (ROOT / Path(*sub.split("."))).with_suffix(
                    ".py"
                ).is_file()
                found.append((sub if is_module else base, node.lineno))
    hx = [(name, line) for name, line in found if name == "hx" or name.startswith(("hx.", "hydra_plugins."))]
    return list(dict.fromkeys(hx))  # ``from m import a, b``: m once


def violations(module: str, source: str, layers: list[Layer], is_package: bool = False) -> list[str]:
    """What is wrong with ``module``'s imports: a module in no layer, or an import of a layer it may not."""
    own = layer_of(module, layers)
    if own is None:
        return [f"{module} is in no layer of {DOC.name}'s table"]
    out = []
    for target, line in imports_of(source, module, is_package):
        theirs = layer_of(target, layers)
        if theirs is None:
            out.append(f"{module}:{line} imports {target}, which is in no layer")
        elif theirs.name != own.name and theirs.name not in own.may_import:
            out.append(f"{module}:{line} ({own.name}) imports {target} ({theirs.name})")
        for package, banned in NEVER.items():
            if (module == package or module.startswith(package + ".")) and target.startswith(banned):
                out.append(f"{module}:{line} imports {target}: {package} never imports the run, store or CLI")
    return out


def sources() -> list[Path]:
    return sorted(p for top in ("hx", "hydra_plugins") for p in (ROOT / top).rglob("*.py"))


@pytest.fixture(scope="module")
def layers() -> list[Layer]:
    return parse_table(DOC.read_text())


def test_the_table_parses_into_layers_each_importing_only_layers_below(layers):
    names = [layer.name for layer in layers]
    assert names[-1] == "core" and layers[-1].may_import == frozenset()
    assert {"api", "cli", "run", "store", "experiments", "policies", "models", "rewards", "envs"} <= set(names)
    assert len(names) == len(set(names))


def test_every_import_of_every_module_follows_the_table(layers):
    found = []
    for path in sources():
        found += violations(module_name(path), path.read_text(), layers, path.name == "__init__.py")
    assert not found, "\n".join(found)


def test_the_check_reports_a_forbidden_import_at_any_depth(layers):
    """A made-up policy importing the store (inside a function) and the CLI (under TYPE_CHECKING),
    a model importing the run: each is reported."""
    policy = ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from hx.cli.main import main\n"
              "def f():\n    from hx.store.tracking import Run\n    return Run\n")
    found = violations("hx.policies.made_up", policy, layers)
    assert any("hx.store.tracking" in v and ":5 " in v for v in found), found
    assert any("hx.cli.main" in v and ":3 " in v for v in found), found
    assert violations("hx.models.made_up", "import hx.run.job\n", layers)
    assert violations("hx.core.made_up", "from hx import experiments\n", layers)  # the core imports nothing
    assert violations("hx.made_up", "", layers) == ["hx.made_up is in no layer of architecture.md's table"]
    assert not violations(
        "hx.cli.made_up", "from hx.run.lifecycle import run_tracked\nfrom hx import config_dir\n", layers
    )


def test_relative_imports_are_resolved(layers):
    assert imports_of("from ..store import tracking\n", "hx.policies.made_up", False) == [("hx.store.tracking", 1)]
    assert violations("hx.policies.made_up", "from ..store import tracking\n", layers)


def test_hx_has_no_top_level_module_but_the_api():
    assert sorted(p.name for p in (ROOT / "hx").glob("*.py")) == ["__init__.py", "api.py"]


def test_hydra_s_job_is_read_once_and_handed_down():
    """HydraConfig is imported by hx.run.job alone, and Job.current() called by hx-run's main alone
    (once per job); everything else is handed the Job."""
    readers, callers = set(), set()
    for path in sources():
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module == "hydra.core.hydra_config":
                readers.add(module_name(path))
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr == "current"
                and isinstance(node.func.value, ast.Name)
                and node.func.value.id == "Job"
            ):
                callers.add(module_name(path))
    assert readers == {"hx.run.job"} and callers == {"hx.cli.main"}, (readers, callers)


def sb3_imports(source: str) -> list[int]:
    """The lines of ``source`` that import ``stable_baselines3`` (or a module of it), at any depth."""
    lines = []
    for node in ast.walk(ast.parse(source)):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else []
        if any(n == "stable_baselines3" or n.startswith("stable_baselines3.") for n in names):
            lines.append(node.lineno)
    return lines


def test_stable_baselines3_is_reached_through_the_adapter_alone():
    """Only the adapter (hx.sb3) and the task agents import stable_baselines3; the policies, the
    experiments, the API and the CLI import SB3's classes from the adapter."""
    found = [f"{module_name(p)}:{line}" for p in sources() for line in sb3_imports(p.read_text())
             if not module_name(p).startswith(SB3_IMPORTERS)]
    assert not found, found
    assert sb3_imports("def f():\n    from stable_baselines3.common.callbacks import BaseCallback\n") == [2]
    assert sb3_imports("import stable_baselines3 as sb3\nfrom hx.sb3.sac_agent import SAC\n") == [1]


MAX_LINES = 300  # a module that outgrows this does more than one thing: split it by concern


def test_no_module_of_hx_is_over_300_lines():
    long = {module_name(p): n for p in sources() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"
