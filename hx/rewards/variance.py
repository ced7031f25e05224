"""Ensemble disagreement: variance across members, summed over output dims [authors]."""
from __future__ import annotations

import torch

from hx.models.prediction import Prediction
from hx.rewards.base import IntrinsicReward


class Variance(IntrinsicReward):
    """``r(s, a) = sum_d Var_i[mu_i(s, a)_d]`` over the E members of ``pred.mean`` (E, B, d).

    The variance is the population variance (divide by E, ``unbiased=False``): it is exactly 0
    when all members agree, and any constant factor E / (E - 1) would only rescale the reward.
    Gradients flow through it (``disagreement_diff`` ascends it through frozen models); wrap the
    call in ``torch.no_grad()`` where none are needed.
    """

    needs_variance = False
    needs_next_obs = False
    min_members = 2

    def __call__(self, pred: Prediction, next_obs: torch.Tensor | None = None) -> torch.Tensor:
        """Returns: (B,) the summed across-member variance."""
        self.check(pred, next_obs)
        return pred.mean.var(dim=0, unbiased=False).sum(dim=-1)  # (E, B, d) -> (B, d) -> (B,)
