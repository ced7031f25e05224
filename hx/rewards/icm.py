"""Forward-model prediction error on the observed transition (ICM) [authors]."""
from __future__ import annotations

import torch

from hx.models.prediction import Prediction
from hx.rewards.base import IntrinsicReward
from hx.rewards.contracts import ICMContract


class ICM(ICMContract, IntrinsicReward):
    """``r(s, a, s') = sum_d ((mean_i s'_i - s')_d / scale_d)^2`` (docs/methods.md section 2, ICM).

    ``s'_i = pred.next_obs[i]`` is member i's predicted next observation (env units), ``s'`` the
    observed one and ``scale = pred.scale`` the model's output-normalizer std (of the delta for
    ``target="delta"``, of the next state otherwise). Dividing by it gives the error in the
    model's normalized output space, i.e. ``||normalize(mean_i mu_i) - normalize(s')||^2``: for
    ``target="delta"``, ``(obs + denorm(mu) - s') / std = mu - normalize(s' - obs)``, and the
    mean over members commutes with the affine (de)normalization. When ``pred.scale is None``
    (a model that gives no scale) the scale is 1 and the error is in env units.

    With one member (E = 1) this is that member's prediction error; with E > 1 it is the error of
    the ensemble's mean prediction.

    In imagined rollouts the caller has no real ``s'``: it passes the imagined next state (the
    prediction of the one member the rollout follows), so there the reward is the (normalized)
    squared distance of the ensemble mean from that member.

    Gradients flow through ``pred.next_obs``; wrap the call in ``torch.no_grad()`` where none are
    needed.
    """

    def __call__(self, pred: Prediction, next_obs: torch.Tensor | None = None) -> torch.Tensor:
        """Args: pred with ``next_obs`` (E, B, d); next_obs (B, d) observed. Returns: (B,)."""
        self.check(pred, next_obs)
        assert next_obs is not None  # checked above
        predicted = pred.next_obs  # (E, B, d)
        if predicted.dim() != 3 or next_obs.shape != predicted.shape[1:]:
            raise ValueError(
                f"ICM: next_obs must have shape {tuple(predicted.shape[1:])} (B, d) to match "
                f"pred.next_obs {tuple(predicted.shape)} (E, B, d), got {tuple(next_obs.shape)}"
            )
        err = predicted.mean(dim=0) - next_obs  # (B, d) env units
        if pred.scale is not None:
            scale = pred.scale.to(err)
            if scale.shape != err.shape[-1:]:
                raise ValueError(f"ICM: pred.scale must have shape ({err.shape[-1]},), got {tuple(scale.shape)}")
            err = err / scale  # (B, d) normalized output space
        return err.square().sum(dim=-1)  # (B,)
