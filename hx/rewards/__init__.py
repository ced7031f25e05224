"""Intrinsic rewards: pure, batched functions of an ensemble's predictions (and s' where needed).

Each reward is a callable ``reward(pred, next_obs=None) -> Tensor (B,)`` with class attributes
``needs_model``, ``needs_variance``, ``needs_next_obs`` and ``min_members`` (its contract,
hx.rewards.contracts). ``RND`` is the exception that carries its own networks: it reads no model
(``pred=None``) and is refit like one (``fit``, ``fit_every``).

The names below are imported from their modules on first use (PEP 562), so that importing
``hx.rewards.contracts`` (read by start-up validation) imports no torch.
"""
from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hx.rewards.base import IntrinsicReward
    from hx.rewards.icm import ICM
    from hx.rewards.jrd import JRD
    from hx.rewards.jsd import JSD
    from hx.rewards.rnd import RND
    from hx.rewards.variance import Variance

#: each name of the package and the module that defines it
_MODULES = {"ICM": "icm", "JRD": "jrd", "JSD": "jsd", "RND": "rnd", "IntrinsicReward": "base", "Variance": "variance"}


def __getattr__(name: str) -> Any:
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{_MODULES[name]}"), name)


__all__ = ["ICM", "JRD", "JSD", "RND", "IntrinsicReward", "Variance"]
