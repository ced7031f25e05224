"""A batch of m concrete dynamics functions, drawn from a model with ``DynamicsModel.sample``."""
from __future__ import annotations

import torch

from hx.models.layers import Weights, ensemble_forward
from hx.models.normalizer import Standardizer
from hx.models.prediction import Prediction

LOGVAR_MIN, LOGVAR_MAX = -5.0, -1.0  # MAX's bounds on the predicted log-variance


def bounded_logvar(raw: torch.Tensor) -> torch.Tensor:
    """MAX's squashing of a raw output into [-5, -1]: ``-5 + 4 * sigmoid(raw)``."""
    return LOGVAR_MIN + (LOGVAR_MAX - LOGVAR_MIN) * torch.sigmoid(raw)


class SampledModels:
    """m models with fixed weights, queried in environment units.

    The weights are detached: gradients flow to the inputs (e.g. a policy's actions), never into the
    model. For the static ensembles they are views of the live parameters, and the normalizers are
    the model's own, so a ``SampledModels`` is meant to be used until the model's next ``fit``.

    Args:
        weights: per layer ``(W: (m, in, out), b: (m, 1, out))``.
        activation: hidden activation name.
        input_norm: standardizer of ``cat(obs, act)``.
        output_norm: standardizer of the target (the delta or the next state).
        target: ``"delta"`` or ``"next_state"``.
        probabilistic: the output layer holds ``(mean, raw log-variance)``, 2*d wide.
    """

    def __init__(self, weights: Weights, activation: str, input_norm: Standardizer,
                 output_norm: Standardizer, target: str, probabilistic: bool):
        self.weights = list(weights)
        self.activation = activation
        self.input_norm = input_norm
        self.output_norm = output_norm
        self.target = target
        self.probabilistic = probabilistic

    @property
    def size(self) -> int:
        """m, the number of models."""
        return self.weights[0][0].shape[0]

    def predict_normalized(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Outputs at already-normalized inputs.

        Args:
            x: (B, in) or (m, B, in) normalized ``cat(obs, act)``.

        Returns:
            ``(mean: (m, B, d), var: (m, B, d) | None)`` in the normalized output space.
        """
        m = self.size
        if x.ndim == 2:
            x = x.expand(m, *x.shape)  # (m, B, in), no copy
        out = ensemble_forward(x, self.weights, self.activation)  # (m, B, d) or (m, B, 2d)
        if not self.probabilistic:
            return out, None
        mean, raw = out.chunk(2, dim=-1)  # (m, B, d) each
        return mean, bounded_logvar(raw).exp()

    def predict(self, obs: torch.Tensor, act: torch.Tensor) -> Prediction:
        """Predict the next observation with every model.

        Args:
            obs: (B, obs_dim) or (m, B, obs_dim), environment units (one batch for all models, or
                one per model, e.g. when each model follows its own imagined trajectory).
            act: (B, act_dim) or (m, B, act_dim), matching ``obs``.

        Returns:
            Prediction with ``mean``/``var`` (m, B, d) in the normalized output space and
            ``next_obs`` (m, B, obs_dim) in environment units.
        """
        ref = self.input_norm.mean
        obs = torch.as_tensor(obs).to(device=ref.device, dtype=ref.dtype)
        act = torch.as_tensor(act).to(device=ref.device, dtype=ref.dtype)
        if act.ndim < obs.ndim:
            act = act.expand(*obs.shape[:-1], act.shape[-1])
        elif obs.ndim < act.ndim:
            obs = obs.expand(*act.shape[:-1], obs.shape[-1])
        x = self.input_norm.normalize(torch.cat([obs, act], dim=-1))  # (B, in) or (m, B, in)
        mean, var = self.predict_normalized(x)  # (m, B, d)
        out = self.output_norm.denormalize(mean)  # (m, B, d) env units
        next_obs = obs + out if self.target == "delta" else out
        return Prediction(mean=mean, var=var, next_obs=next_obs, scale=self.output_norm.std)
