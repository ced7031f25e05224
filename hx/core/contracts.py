"""The contract of an option's class, found without importing the class's module.

Every option class that a ``_target_`` under conf/ names inherits a contract: a class of its group's
``contracts`` module (``hx.models.contracts``, ``hx.rewards.contracts``, ``hx.policies.contracts``,
``hx.task_agents.contracts``, ``hx.experiments.contracts``) that holds exactly what start-up validation
asks of it (``GROUP``, ``PARAMS``, its needs and families, its ``check_*`` classmethods) and imports
neither torch, Stable-Baselines3 nor MLflow. Each contract names its implementation in
``IMPLEMENTATION`` (``"hx.rewards.icm.ICM"``), so the group's contracts module is its registry:
:func:`contract_of` reads the contracts module of the target's package and never imports the target's
own module. A target no contracts module registers (a user's class on PYTHONPATH) is imported and
asked itself, as its class inherits the group's base contract through the group's base class.
"""
from __future__ import annotations

import importlib
import importlib.util
from functools import cache

CONTRACTS = "contracts"  # the module of a package that registers its classes' contracts


def contract_of(target: str) -> type | None:
    """The contract registered for ``target`` (``module.ClassName``) by the ``contracts`` module of
    the target module's package, or None when none registers it (then the caller imports the target)."""
    module = target.rpartition(".")[0]
    package = module.rpartition(".")[0]
    return _registry(package).get(target) if package else None


@cache
def _registry(package: str) -> dict[str, type]:
    """``IMPLEMENTATION -> contract`` of ``<package>.contracts`` (empty when the package has none)."""
    name = f"{package}.{CONTRACTS}"
    try:
        if importlib.util.find_spec(name) is None:
            return {}
    except (ImportError, ValueError):  # the package itself cannot be imported: the caller says why
        return {}
    found = importlib.import_module(name)
    return {vars(cls)["IMPLEMENTATION"]: cls for cls in vars(found).values()
            if isinstance(cls, type) and cls.__module__ == name and "IMPLEMENTATION" in vars(cls)}


def declared(target: str) -> type:
    """What the class ``target`` names declares: its registered contract, or, where none is registered
    (a user's class), the class itself, imported."""
    from hydra.utils import get_class

    return contract_of(target) or get_class(target)


def implementation_name(cls: type) -> str:
    """The dotted name of the class ``cls`` stands for in messages: a registered contract's
    ``IMPLEMENTATION`` (``hx.rewards.rnd.RND`` for ``RNDContract``), else the class's own name."""
    return vars(cls).get("IMPLEMENTATION") or f"{cls.__module__}.{cls.__qualname__}"
