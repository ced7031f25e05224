"""Policy optimizers: MCTS in a tabulated model for finite envs (hx.policies.finite), SAC-based
policies for continuous ones (hx.policies.base), built on the SB3 adapter (hx.sb3), and the random
baseline of both.

The names below are imported from their modules on first use (PEP 562), so that importing
``hx.policies.contracts`` (the policies' declarations, read by start-up validation) imports no torch.
"""
from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hx.policies.finite import FinitePolicy
    from hx.policies.mcts import MCTS, MCTSPolicy, rollout_returns
    from hx.policies.model_table import ModelTable, TablePlanner, nearest_rows, tabulate
    from hx.policies.random import RandomPolicy

#: each name of the package and the module that defines it
_MODULES = {"FinitePolicy": "finite", "MCTS": "mcts", "MCTSPolicy": "mcts", "rollout_returns": "mcts",
            "ModelTable": "model_table", "TablePlanner": "model_table", "nearest_rows": "model_table",
            "tabulate": "model_table", "RandomPolicy": "random"}


def __getattr__(name: str) -> Any:
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{_MODULES[name]}"), name)


__all__ = ["MCTS", "FinitePolicy", "MCTSPolicy", "ModelTable", "RandomPolicy", "TablePlanner", "nearest_rows",
           "rollout_returns", "tabulate"]
