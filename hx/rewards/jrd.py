"""Jensen-Renyi divergence (order 2) of a uniform mixture of diagonal Gaussians (MAX) [max]."""
from __future__ import annotations

import math

import torch

from hx.models.prediction import Prediction
from hx.rewards.base import IntrinsicReward


def renyi2_mixture_entropy(mean: torch.Tensor, var: torch.Tensor) -> torch.Tensor:
    """Renyi entropy of order 2 of the uniform mixture of E diagonal Gaussians, per batch item.

    ``H2(mix) = -log int p_mix(x)^2 dx = -log[(1/E^2) sum_ij N(mu_i; mu_j, V_i + V_j)]``,
    evaluated in log-space with one logsumexp over all E^2 pairs.

    Args:
        mean: (E, B, d) component means.
        var: (E, B, d) component variances (> 0).

    Returns:
        (B,) the entropy in nats.
    """
    n_members, _, d = mean.shape
    diff = mean.unsqueeze(1) - mean.unsqueeze(0)  # (E, E, B, d): mu_i - mu_j
    var_sum = var.unsqueeze(1) + var.unsqueeze(0)  # (E, E, B, d): v_i + v_j
    log_norm = -0.5 * (  # (E, E, B): log N(mu_i; mu_j, V_i + V_j)
        (diff.square() / var_sum).sum(dim=-1)
        + torch.log(var_sum).sum(dim=-1)
        + d * math.log(2.0 * math.pi)
    )
    log_pairs = torch.logsumexp(log_norm.flatten(0, 1), dim=0)  # (B,)
    return -(log_pairs - 2.0 * math.log(n_members))


def renyi2_gaussian_entropy(var: torch.Tensor) -> torch.Tensor:
    """Renyi entropy of order 2 of diagonal Gaussians: ``0.5 * sum_d log v_d + (d/2) log(4 pi)``.

    Args:
        var: (..., d) variances.

    Returns:
        (...,) the entropies in nats.
    """
    d = var.shape[-1]
    return 0.5 * torch.log(var).sum(dim=-1) + 0.5 * d * math.log(4.0 * math.pi)


class JRD(IntrinsicReward):
    """``r = H2(mixture) - mean_i H2(N_i)`` of the E Gaussians ``N(mu_i, diag v_i)`` (REFERENCE 2).

    Computed in the space the model predicts in (the normalized delta for ``max_ensemble``). The
    full normalizing constants are kept in both terms (they cancel only when all variances are
    equal). Memory is O(E^2 * B * d): chunk B at the caller for very large batches.

    The value is NOT clamped at 0: Renyi-2 entropy is not concave, so members that agree on the
    mean but differ in variance can give a small negative JRD (e.g. -0.03 nats for E = 5, d = 3,
    log-variances spread over [-0.5, 0.5]); it is 0 when all members agree and grows as the means
    spread, which is what exploration reads.

    Raises:
        ValueError: if the prediction carries no variances (``pred.var is None``).
    """

    needs_variance = True
    needs_next_obs = False
    min_members = 2

    def __call__(self, pred: Prediction, next_obs: torch.Tensor | None = None) -> torch.Tensor:
        """Returns: (B,) the Jensen-Renyi divergence in nats."""
        self.check(pred, next_obs)
        assert pred.var is not None  # checked above
        mix = renyi2_mixture_entropy(pred.mean, pred.var)  # (B,)
        parts = renyi2_gaussian_entropy(pred.var).mean(dim=0)  # (E, B) -> (B,)
        return mix - parts
