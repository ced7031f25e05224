"""Intrinsic rewards: pure, batched functions of an ensemble's predictions (and s' where needed).

Each reward is a callable ``reward(pred, next_obs=None) -> Tensor (B,)`` with class attributes
``needs_model``, ``needs_variance``, ``needs_next_obs`` and ``min_members`` (see
``IntrinsicReward``). ``RND`` is the exception that carries its own networks: it reads no model
(``pred=None``) and is refit like one (``fit``, ``fit_every``).
"""
from __future__ import annotations

from hx.rewards.base import IntrinsicReward
from hx.rewards.icm import ICM
from hx.rewards.jrd import JRD
from hx.rewards.jsd import JSD
from hx.rewards.rnd import RND
from hx.rewards.variance import Variance

__all__ = ["ICM", "JRD", "JSD", "RND", "IntrinsicReward", "Variance"]
