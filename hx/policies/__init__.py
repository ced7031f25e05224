"""Policy optimizers: MCTS in a tabulated model for discrete envs, and the random baseline."""
from __future__ import annotations

from hx.policies.mcts import MCTS, MCTSPolicy, rollout_returns
from hx.policies.model_table import ModelTable, nearest_rows, tabulate
from hx.policies.random import RandomPolicy

__all__ = ["MCTS", "MCTSPolicy", "ModelTable", "RandomPolicy", "nearest_rows", "rollout_returns", "tabulate"]
