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
    """

    mean: torch.Tensor
    var: torch.Tensor | None
    next_obs: torch.Tensor

    @property
    def members(self) -> int:
        return self.mean.shape[0]
