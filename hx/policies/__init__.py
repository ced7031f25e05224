"""Policy optimizers: MCTS in a tabulated model for finite envs (hx.policies.finite), SAC-based
policies for continuous ones (hx.policies.base), built on the SB3 adapter (hx.sb3), and the random
baseline of both."""
from __future__ import annotations

from hx.policies.finite import FinitePolicy
from hx.policies.mcts import MCTS, MCTSPolicy, rollout_returns
from hx.policies.model_table import ModelTable, TablePlanner, nearest_rows, tabulate
from hx.policies.random import RandomPolicy

__all__ = ["MCTS", "FinitePolicy", "MCTSPolicy", "ModelTable", "RandomPolicy", "TablePlanner", "nearest_rows",
           "rollout_returns", "tabulate"]
