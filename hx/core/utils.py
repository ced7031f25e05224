"""Seeding, device selection and the optimizer every trained network of hx uses."""
from __future__ import annotations

import random
from typing import TYPE_CHECKING

import numpy as np
import torch

from hx.core.adam import EagerAdam, EagerAdamW

if TYPE_CHECKING:
    import gymnasium


def flat_dim(space: gymnasium.Space) -> int:
    """The length of a flat space's vectors (a Box of shape ``(d,)``): its shape's first entry."""
    if not space.shape:
        raise ValueError(f"expected a space of vectors, got {space}")
    return int(space.shape[0])


def seed_everything(seed: int) -> None:
    """One seed for python, numpy and torch (the env is seeded at its first reset)."""
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def resolve_device(device: str | torch.device) -> torch.device:
    """`auto` -> CUDA when present, else CPU; anything else is passed to torch.device."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


def make_adam(params, lr: float, weight_decay: float = 0.0, decoupled: bool = True) -> torch.optim.Optimizer:
    """Adam over ``params``: AdamW (decoupled decay) or Adam's coupled L2, fused where the device
    has a fused kernel (a memory-bound step several times faster on a CPU), else the default; torch's
    classes without their import of torch._dynamo (hx.core.adam)."""
    cls = EagerAdamW if decoupled else EagerAdam
    params = list(params)
    try:
        return cls(params, lr=lr, weight_decay=weight_decay, fused=True)
    except (RuntimeError, TypeError, ValueError):  # no fused kernel for this device/dtype
        return cls(params, lr=lr, weight_decay=weight_decay)
