"""Jensen-Shannon divergence of categorical next-state predictions (MAX on the chain) [supp]."""
from __future__ import annotations

import math

import torch

from hx.models.prediction import Prediction
from hx.rewards.base import IntrinsicReward
from hx.rewards.contracts import JSDContract


class JSD(JSDContract, IntrinsicReward):
    """``r = H(mean_i P_i) - mean_i H(P_i)`` with ``P_i = softmax(mu_i / temperature)``.

    Each member's output ``pred.mean[i]`` (B, d) is read as the logits of a categorical
    distribution over d outcomes (on the chain: over the next state). Entropies are in nats and
    computed from ``log_softmax`` and ``logsumexp`` (no log of a vanishing probability). The
    result is clamped at 0 to remove round-off below zero (the JSD itself is non-negative).

    Args:
        temperature: divides the logits before the softmax (> 0); lower is sharper.
    """

    def __init__(self, temperature: float = 1.0) -> None:
        self.check_params({"temperature": temperature})
        self.temperature = float(temperature)

    def __call__(self, pred: Prediction, next_obs: torch.Tensor | None = None) -> torch.Tensor:
        """Returns: (B,) the JSD of the E categorical distributions, in nats."""
        self.check(pred, next_obs)
        log_p = torch.log_softmax(pred.mean / self.temperature, dim=-1)  # (E, B, d)
        mean_entropy = -(log_p.exp() * log_p).sum(dim=-1).mean(dim=0)  # (B,)
        log_mix = torch.logsumexp(log_p, dim=0) - math.log(pred.members)  # (B, d)
        mix_entropy = -(log_mix.exp() * log_mix).sum(dim=-1)  # (B,)
        return (mix_entropy - mean_entropy).clamp_min(0.0)

    def __repr__(self) -> str:
        return f"JSD(temperature={self.temperature})"
