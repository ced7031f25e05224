"""Ensemble disagreement: variance across members, summed over state dims [authors]."""
from __future__ import annotations

import torch

from hx.models.prediction import Prediction
from hx.rewards.base import IntrinsicReward
from hx.rewards.contracts import VarianceContract


class Variance(VarianceContract, IntrinsicReward):
    """``r(s, a) = sum_d Var_i[f_i(s, a)_d]`` over the E members.

    The variance is the population variance (divide by E, ``unbiased=False``): it is exactly 0
    when all members agree, and any constant factor E / (E - 1) would only rescale the reward.
    Gradients flow through it (``disagreement_diff`` ascends it through frozen models); wrap the
    call in ``torch.no_grad()`` where none are needed.

    Args:
        space: ``"next_state"`` (default, the authors' code): the variance of ``pred.next_obs``,
            the predicted next states in environment units. ``"output"``: the variance of
            ``pred.mean``, the model's normalized output, which weights every state dimension by
            the inverse variance of its observed deltas. On a model that predicts un-normalized
            next states (the chain's) the two are the same.
    """

    def __init__(self, space: str = "next_state") -> None:
        self.check_params({"space": space})
        self.space = space

    def __call__(self, pred: Prediction, next_obs: torch.Tensor | None = None) -> torch.Tensor:
        """Returns: (B,) the summed across-member variance."""
        self.check(pred, next_obs)
        values = pred.next_obs if self.space == "next_state" else pred.mean  # (E, B, d)
        return values.var(dim=0, unbiased=False).sum(dim=-1)  # (E, B, d) -> (B, d) -> (B,)

    def __repr__(self) -> str:
        return f"Variance(space={self.space!r})"
