"""Checkpoint state of the networks hx trains itself (dynamics models, RND's predictor)."""
from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Protocol

import torch

if TYPE_CHECKING:
    from hx.models.minibatch_indices import IndexSampler


class _Fitted(Protocol):
    """What the mixin reads of the class it is mixed into (an nn.Module that is Refitted)."""

    _optimizer: torch.optim.Optimizer | None
    index_sampler: IndexSampler

    def state_dict(self) -> dict[str, Any]: ...

    def load_state_dict(self, state_dict: Mapping[str, Any]) -> Any: ...

    @property
    def optimizer(self) -> torch.optim.Optimizer: ...


class FittedState:
    """Mixin for an ``nn.Module`` with a lazily built ``optimizer`` (kept in ``_optimizer``) and an
    ``index_sampler`` of minibatch streams: ``get_state`` / ``set_state`` for a checkpoint."""

    _optimizer: torch.optim.Optimizer | None

    def get_state(self: _Fitted) -> dict:
        """Weights and buffers (normalizers included), optimizer, minibatch streams."""
        optimizer = None if self._optimizer is None else self._optimizer.state_dict()
        return {"module": self.state_dict(), "optimizer": optimizer, "sampler": self.index_sampler.get_state()}

    def set_state(self: _Fitted, state: dict) -> None:
        self.load_state_dict(state["module"])
        self._optimizer = None
        if state["optimizer"] is not None:
            self.optimizer.load_state_dict(state["optimizer"])
        self.index_sampler.set_state(state["sampler"])
