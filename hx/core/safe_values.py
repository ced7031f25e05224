"""Values a weights-only unpickler accepts: a checkpoint's numpy arrays (and numpy scalars) turned
into tensors on the way in (:func:`to_safe`) and back on the way out (:func:`from_safe`), so that
``torch.load(weights_only=True)`` reads every checkpoint (:mod:`hx.core.checkpoint`)."""
from __future__ import annotations

from typing import Any


def to_safe(value: Any) -> Any:
    """``value`` with every numpy array (and numpy scalar) turned into something weights-only
    loading accepts: arrays become ``{"__ndarray__": tensor, "dtype": str}``."""
    import numpy as np
    import torch

    if isinstance(value, np.ndarray):
        dtype = str(value.dtype)
        data = value.astype(np.int64) if value.dtype == np.uint32 else value
        return {"__ndarray__": torch.from_numpy(np.ascontiguousarray(data)).clone(), "dtype": dtype}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {k: to_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        items = [to_safe(v) for v in value]
        return items if isinstance(value, list) else tuple(items)
    return value


def from_safe(value: Any) -> Any:
    """The inverse of :func:`to_safe`."""
    if isinstance(value, dict):
        if "__ndarray__" in value:
            return value["__ndarray__"].numpy().astype(value["dtype"])
        return {k: from_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        items = [from_safe(v) for v in value]
        return items if isinstance(value, list) else tuple(items)
    return value
