"""MAX's probabilistic ensemble: each member outputs a diagonal Gaussian over the normalized target."""
from __future__ import annotations

import torch

from hx.models.contracts import MaxEnsembleContract
from hx.models.ensemble import StaticEnsemble
from hx.models.sampled_models import bounded_logvar


class MaxEnsemble(MaxEnsembleContract, StaticEnsemble):
    """E Gaussian MLPs: output ``(mean, raw)``, log-variance ``-5 + 4 * sigmoid(raw)`` in [-5, -1].

    Trained on the Gaussian negative log-likelihood [max]. Paper settings: E=32, 4 x 512, swish.
    Arguments: those of :class:`~hx.models.base.DynamicsModel`; ``activation`` defaults to swish.
    """

    def __init__(self, *, activation: str = "swish", **kwargs):
        super().__init__(activation=activation, **kwargs)

    def loss(self, out: torch.Tensor, y: torch.Tensor) -> dict[str, torch.Tensor]:
        """Gaussian NLL (without the constant), averaged over members, batch and dimensions."""
        mean, raw = out.chunk(2, dim=-1)  # (E, b, d) each
        logvar = bounded_logvar(raw)  # (E, b, d) in [-5, -1]
        sq = (mean - y).pow(2)
        nll = 0.5 * (sq * torch.exp(-logvar) + logvar).mean()
        return {"loss": nll, "mse": sq.mean().detach()}
