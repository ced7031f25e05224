"""Intrinsic rewards: pure, batched functions of an ensemble's predictions (and s' where needed).

Each reward is a callable ``reward(pred, next_obs=None) -> Tensor (B,)`` with class attributes
``needs_variance``, ``needs_next_obs`` and ``min_members`` (see ``IntrinsicReward``).
"""
from __future__ import annotations

from hx.rewards.base import IntrinsicReward
from hx.rewards.jrd import JRD
from hx.rewards.jsd import JSD
from hx.rewards.variance import Variance

__all__ = ["IntrinsicReward", "JRD", "JSD", "Variance"]
