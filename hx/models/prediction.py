"""What every dynamics model returns: batched predictions of E sampled functions."""
from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Prediction:
    """Predictions of E functions at the same B inputs.

    Attributes:
        mean: (E, B, d) network output, in the model's output space: the normalized state delta
            (``target="delta"``) or the next-observation vector (``target="next_state"``).
        var: (E, B, d) predictive variance in the same space, for probabilistic models; else None.
        next_obs: (E, B, d_obs) predicted next observation in environment units.
        scale: (d_obs,) the output normalizer's std in environment units (of the delta for
            ``target="delta"``, of the next state otherwise): ``(next_obs_i - s') / scale`` is the
            error in the model's normalized output space. None when the model gives none.
    """

    mean: torch.Tensor
    var: torch.Tensor | None
    next_obs: torch.Tensor
    scale: torch.Tensor | None = None

    @property
    def members(self) -> int:
        return self.mean.shape[0]
