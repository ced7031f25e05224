"""What every intrinsic reward of hx shares: its declared needs and an input check."""
from __future__ import annotations

import torch

from hx.core.params import Declared
from hx.models.prediction import Prediction


class IntrinsicReward(Declared):
    """Base class of the intrinsic rewards: a callable ``(pred, next_obs=None) -> (B,)``.

    Class attributes tell the caller what the reward needs, so that a wrong pairing of model and
    reward fails at start-up rather than deep in a run:

    Attributes:
        needs_variance: the reward reads ``pred.var`` (a probabilistic model, e.g. ``max_ensemble``).
        needs_next_obs: the reward needs the observed next observation ``s'``.
        min_members: the smallest ensemble size E for which the reward is defined.
        needs_model: the reward reads a dynamics model's predictions (all but ``rnd``, which
            carries its own networks and gets ``pred=None``).
        learns: the reward has networks of its own, refit from the exploration buffer like a model
            (``fit``, ``fit_every``, ``get_state`` / ``set_state``); logged as ``<label>_loss``.
        label: the name of its fit loss in the logs, when it learns.
        families: the env families whose predictions it can read (``"discrete"``: a model's
            outputs are logits over the finite next states); ``family_reason`` says why, when not all.
    """

    GROUP = "reward"
    needs_model: bool = True
    needs_variance: bool = False
    needs_next_obs: bool = False
    min_members: int = 1
    learns: bool = False
    label: str = "reward"
    families: tuple[str, ...] = ("discrete", "continuous")
    family_reason: str = ""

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
