"""What every intrinsic reward of hx shares: its declared needs and an input check."""
from __future__ import annotations

import torch

from hx.models.prediction import Prediction
from hx.rewards.contracts import RewardContract


class IntrinsicReward(RewardContract):
    """Base class of the intrinsic rewards: a callable ``(pred, next_obs=None) -> (B,)``.

    What a reward needs (``needs_model``, ``needs_variance``, ``needs_next_obs``, ``min_members``,
    ``families``) and whether it learns is its contract (:class:`hx.rewards.contracts.RewardContract`),
    which each reward class inherits with its own; :meth:`check` holds a prediction to it.
    """

    def check(self, pred: Prediction, next_obs: torch.Tensor | None = None) -> None:
        """Raise ValueError if ``pred`` (or ``next_obs``) cannot feed this reward."""
        name = type(self).__name__
        if pred.mean.dim() != 3:
            raise ValueError(f"{name}: pred.mean must have shape (E, B, d), got {tuple(pred.mean.shape)}")
        if pred.members < self.min_members:
            raise ValueError(
                f"{name}: needs at least {self.min_members} ensemble members, got {pred.members}"
            )
        if self.needs_variance:
            if pred.var is None:
                raise ValueError(
                    f"{name}: needs predictive variances (pred.var), but the model gave none; "
                    "use a probabilistic model such as max_ensemble"
                )
            if pred.var.shape != pred.mean.shape:
                raise ValueError(
                    f"{name}: pred.var shape {tuple(pred.var.shape)} != pred.mean shape "
                    f"{tuple(pred.mean.shape)}"
                )
        if self.needs_next_obs and next_obs is None:
            raise ValueError(f"{name}: needs the observed next observation next_obs")

    def __call__(self, pred: Prediction, next_obs: torch.Tensor | None = None) -> torch.Tensor:
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"
