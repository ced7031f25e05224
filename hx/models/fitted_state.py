"""Checkpoint state of the networks hx trains itself (dynamics models, RND's predictor)."""
from __future__ import annotations


class FittedState:
    """Mixin for an ``nn.Module`` with a lazily built ``optimizer`` (kept in ``_optimizer``) and an
    ``index_sampler`` of minibatch streams: ``get_state`` / ``set_state`` for a checkpoint."""

    def get_state(self) -> dict:
        """Weights and buffers (normalizers included), optimizer, minibatch streams."""
        optimizer = None if self._optimizer is None else self._optimizer.state_dict()
        return {"module": self.state_dict(), "optimizer": optimizer, "sampler": self.index_sampler.get_state()}

    def set_state(self, state: dict) -> None:
        self.load_state_dict(state["module"])
        self._optimizer = None
        if state["optimizer"] is not None:
            self.optimizer.load_state_dict(state["optimizer"])
        self.index_sampler.set_state(state["sampler"])
