"""Jensen-Renyi divergence (order 2) of a uniform mixture of diagonal Gaussians (MAX) [max]."""
from __future__ import annotations

import math

import torch

from hx.models.prediction import Prediction
from hx.models.sampled_models import LOGVAR_MAX
from hx.rewards.base import IntrinsicReward
from hx.rewards.contracts import JRDContract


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


def rescale_variance(var: torch.Tensor, decay: float, max_log_var: float = LOGVAR_MAX) -> torch.Tensor:
    """MAX's damping of predicted variances before the divergence [max, ``rescale_var``]:
    ``v -> exp(max_log_var) - decay * (exp(max_log_var) - v)``, which pulls every variance towards
    the largest one the model can predict. ``decay = 1`` leaves ``v`` as it is."""
    top = math.exp(max_log_var)
    return top - decay * (top - var)


class JRD(JRDContract, IntrinsicReward):
    """``r = H2(mixture) - mean_i H2(N_i)`` of the E Gaussians ``N(mu_i, diag v_i)`` [max].

    Computed in the space the model predicts in (the normalized delta for ``max_ensemble``, as MAX
    renormalizes its deltas by their std). Before the divergence every variance is rescaled as MAX
    does (:func:`rescale_variance` with ``decay``, MAX's ``renyi_decay``, 0.1 by default, and
    ``max_log_var`` = -1, the upper bound of the ensemble's log-variance): with decay 0.1 the
    variances all sit in ``[0.9 e^-1, e^-1]`` and the reward is driven by the means' spread.
    ``decay = 1`` is the exact divergence of the predicted Gaussians. The
    full normalizing constants are kept in both terms (they cancel only when all variances are
    equal). Memory is O(E^2 * B * d): chunk B at the caller for very large batches.

    The value is NOT clamped at 0: Renyi-2 entropy is not concave, so members that agree on the
    mean but differ in variance can give a small negative JRD (e.g. -0.03 nats for E = 5, d = 3,
    log-variances spread over [-0.5, 0.5]); it is 0 when all members agree and grows as the means
    spread, which is what exploration reads.

    Args:
        decay: MAX's ``renyi_decay`` in (0, 1]; 1 = no rescaling.
        max_log_var: the log-variance every variance is pulled towards.

    Raises:
        ValueError: if the prediction carries no variances (``pred.var is None``).
    """

    def __init__(self, decay: float = 0.1, max_log_var: float = LOGVAR_MAX) -> None:
        self.check_params({"decay": decay, "max_log_var": max_log_var})
        self.decay, self.max_log_var = float(decay), float(max_log_var)

    def __call__(self, pred: Prediction, next_obs: torch.Tensor | None = None) -> torch.Tensor:
        """Returns: (B,) the Jensen-Renyi divergence in nats."""
        self.check(pred, next_obs)
        assert pred.var is not None  # checked above
        var = pred.var if self.decay == 1.0 else rescale_variance(pred.var, self.decay, self.max_log_var)
        mix = renyi2_mixture_entropy(pred.mean, var)  # (B,)
        parts = renyi2_gaussian_entropy(var).mean(dim=0)  # (E, B) -> (B,)
        return mix - parts

    def __repr__(self) -> str:
        return f"JRD(decay={self.decay}, max_log_var={self.max_log_var})"
