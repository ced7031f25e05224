"""The options' contracts (hx.core.contracts): every class a ``_target_`` under conf/ names, of the
groups start-up validation asks, has a registered torch-free contract that the class inherits, so
that validation (which reads the contract alone) and the run (which builds the class) cannot disagree."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hydra.utils import get_class

from hx import config_dir
from hx.core.constructor_keys import constructor_keys, signature_keys, source_keys
from hx.core.contracts import contract_of, implementation_name
from hx.core.params import Declared

CONF = Path(config_dir())
#: what the experiments' base declares for each implementation to define (its loop, what a dry run
#: counts), which validation does not call
IMPLEMENTED = {"run", "env_steps"}
#: the groups validation asks (hx.cli.validation.check_classes), each with its base contract
GROUPS = {"model": "hx.models.contracts.ModelContract", "reward": "hx.rewards.contracts.RewardContract",
          "policy": "hx.policies.contracts.PolicyContract", "task_agent": "hx.task_agents.contracts.TaskAgentContract",
          "experiment": "hx.experiments.base.Experiment"}


def _targets() -> list[tuple[str, str]]:
    """(group, target) of every option yaml of those groups, and of each env family's explore loop
    (``conf/experiment/explore.yaml``'s ``_target_`` is ``${env.explore}``)."""
    found = set()
    for group in GROUPS:
        for path in sorted((CONF / group).glob("*.yaml")):
            text = path.read_text()
            node = yaml.safe_load(text) or {}
            if text.startswith("# @package _global_"):  # the option's node under its group's key
                node = node.get(group) or {}
            target = node.get("_target_")
            if target and not str(target).startswith("${"):
                found.add((group, str(target)))
    for path in sorted((CONF / "family").glob("*.yaml")):
        found.add(("experiment", str(yaml.safe_load(path.read_text())["explore"])))
    return sorted(found)


TARGETS = _targets()


def test_the_targets_are_found():
    """The list below is every option of the groups, not an empty parametrization."""
    groups = {group for group, _ in TARGETS}
    assert groups == set(GROUPS), groups
    assert {("experiment", "hx.experiments.explore_discrete.ExploreDiscrete"),
            ("experiment", "hx.experiments.transfer.Transfer")} <= set(TARGETS)
    assert len(TARGETS) >= 18, TARGETS


def _declared_names(contract: type) -> set[str]:
    """Every attribute a contract (and the contracts it builds on) declares, dunders aside."""
    return {name for klass in contract.__mro__ if klass is not object and issubclass(klass, Declared)
            and _is_contract_side(klass) for name in vars(klass) if not name.startswith("__")}


def _is_contract_side(klass: type) -> bool:
    """A class of a contracts module, or a torch-free base they build on (hx.core.params,
    hx.experiments.base and .explore: the experiments' bases are their own contracts)."""
    return klass.__module__.endswith(".contracts") or klass.__module__ in (
        "hx.core.params", "hx.experiments.base", "hx.experiments.explore")


@pytest.mark.parametrize("group, target", TARGETS, ids=[t for _, t in TARGETS])
def test_each_target_has_a_contract_its_class_inherits(group, target):
    contract = contract_of(target)
    assert contract is not None, f"no contracts module registers {target}"
    assert vars(contract)["IMPLEMENTATION"] == target and implementation_name(contract) == target
    assert issubclass(contract, get_class(GROUPS[group])), (contract, GROUPS[group])
    implementation = get_class(target)  # imports the class's module (torch, SB3)
    assert issubclass(implementation, contract), f"{target} does not inherit {contract.__qualname__}"
    # nothing the contract declares is declared again on the implementation's side, where validation
    # would not see it
    declared = _declared_names(contract)
    for klass in implementation.__mro__:
        if klass is object or _is_contract_side(klass):
            continue
        again = declared & {name for name in vars(klass) if not name.startswith("__")} - IMPLEMENTED
        assert not again, f"{klass.__module__}.{klass.__qualname__} declares {sorted(again)} outside its contract"


def test_a_nested_contract_names_a_class_that_inherits_it():
    """``policy.agent`` and ``policy.reward_norm`` are declared by contracts whose dataclasses a policy
    builds; the check of ``+key=value`` additions reads the dataclass's fields through ``IMPLEMENTATION``."""
    seen = set()
    for _, target in TARGETS:
        for nested in get_class(target).NESTED.values():
            if "IMPLEMENTATION" in vars(nested):
                seen.add(nested.__qualname__)
                assert issubclass(get_class(vars(nested)["IMPLEMENTATION"]), nested), nested
    assert seen == {"AgentTermsContract", "RewardNormContract"}, seen


def test_the_contracts_import_no_torch_sb3_nor_mlflow():
    """In a fresh interpreter: every contract of every target resolved, and none of the heavy modules loaded."""
    code = (f"import sys\nfrom hx.core.contracts import contract_of\n"
            f"missing = [t for t in {[t for _, t in TARGETS]!r} if contract_of(t) is None]\n"
            "print(missing, [m for m in ('torch', 'stable_baselines3', 'mlflow', 'matplotlib') if m in sys.modules])")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["[]", "[]"], proc.stdout


def test_a_target_no_contracts_module_registers_has_none():
    """A user's class (no package, or a package without a contracts module) is imported by validation instead."""
    assert contract_of("my_reward.MyReward") is None
    assert contract_of("hx.core.params.Declared") is None  # hx.core.contracts registers nothing
    assert contract_of("hx.rewards.icm.NotThere") is None
    assert implementation_name(Declared) == "hx.core.params.Declared"


def test_the_names_the_rules_accept_are_the_ones_implemented():
    """The choices a contract's rule lists are the ones the implementation has functions for."""
    from hx.models.contracts import ACTIVATION_NAMES
    from hx.models.layers import ACTIVATIONS
    from hx.rewards import rnd
    from hx.rewards.contracts import RND_ACTIVATIONS

    assert ACTIVATION_NAMES == tuple(ACTIVATIONS)
    assert RND_ACTIVATIONS == tuple(sorted(rnd._GAINS))


def _nested_contracts() -> list[type]:
    return sorted({nested for _, target in TARGETS for nested in get_class(target).NESTED.values()
                   if "IMPLEMENTATION" in vars(nested)}, key=lambda c: c.__qualname__)


@pytest.mark.parametrize("target", [t for _, t in TARGETS] + [vars(c)["IMPLEMENTATION"] for c in _nested_contracts()])
def test_the_keys_read_from_a_registered_class_s_source_are_its_signature_s(target):
    """What a ``+key=value`` addition may name, read from the source without importing the class, is
    what the imported class's constructor chain takes."""
    module, _, name = target.rpartition(".")
    from_source = source_keys(module, name)
    assert from_source is not None, f"{target}: the source does not settle its constructor"
    assert from_source == signature_keys(get_class(target)), target


def test_a_class_outside_hx_is_asked_through_its_signature():
    class Outside:
        def __init__(self, size: int, *, rate: float = 0.1, label: str = "x") -> None: ...

    assert source_keys("collections", "OrderedDict") is None  # not hx's source: the caller imports
    assert source_keys("hx.models.ensemble", "NotThere") is None
    assert constructor_keys(Outside) == {"rate", "label"}


ADDITIONS = [("env=chain", "method=ours", "+model.foo=1"), ("env=acrobot", "method=ours", "+policy.agent.foo=1"),
             ("env=acrobot", "method=ours", "+reward.foo=1"), ("env=acrobot", "method=ours", "+experiment.foo=1")]


def test_an_addition_nothing_reads_is_refused_before_torch_is_imported(tmp_path):
    """In a fresh interpreter, as hx-run's main: each refusal names the key, and torch is not loaded."""
    code = (
        "import json, sys\nfrom hydra.core.global_hydra import GlobalHydra\nfrom hx.cli.main import main\n"
        f"for args in {ADDITIONS!r}:\n"
        "    sys.argv = ['hx-run', *args, 'scale=smoke']\n"
        "    try:\n        code = main()\n    except SystemExit as stop:\n        code = stop.code\n"
        "    GlobalHydra.instance().clear()\n"
        "    print(json.dumps([code, 'torch' in sys.modules]), flush=True)\n")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MLFLOW_TRACKING_URI": ""})
    assert proc.returncode == 0, proc.stderr
    assert [json.loads(line) for line in proc.stdout.splitlines()] == [[2, False]] * len(ADDITIONS), proc.stderr
    for args in ADDITIONS:
        assert f"{args[-1]} is not allowed: nothing reads a new key 'foo'" in proc.stderr
