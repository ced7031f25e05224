"""Static ensembles: E MLPs stored as stacked weights and trained as one batched network."""
from __future__ import annotations

import torch

from hx.models.base import DynamicsModel
from hx.models.contracts import EnsembleContract
from hx.models.layers import ensemble_forward, init_layers_, layer_dims, make_ensemble_params
from hx.models.sampled_models import SampledModels


class StaticEnsemble(DynamicsModel):
    """E members with their own weights ``(E, in, out)``; each member its own minibatch stream.

    Subclasses declare ``probabilistic`` in their contract (output 2*d wide) and define :meth:`loss`.
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        out = self.out_dim * (2 if self.probabilistic else 1)
        self.shapes = layer_dims(self.in_dim, self.hidden_sizes, out)
        self.weights, self.biases = make_ensemble_params(self.ensemble_size, self.shapes, self.device)
        if self.init != "torch":
            self.reset_parameters()

    def layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Per layer ``(W: (E, in, out), b: (E, 1, out))``, the live parameters."""
        return list(zip(self.weights, self.biases, strict=True))

    def reset_parameters(self) -> None:
        init_layers_(self.layers(), self.init, self.activation)

    def sample(self, m: int | None = None) -> SampledModels:
        """All E members (``m`` None or E), or a random subset of m distinct members."""
        e = self.ensemble_size
        m = e if m is None else m
        if not 1 <= m <= e:
            raise ValueError(f"m must be in [1, ensemble_size={e}] for a static ensemble, got {m}")
        layers = [(w.detach(), b.detach()) for w, b in self.layers()]
        if m < e:
            keep = torch.randperm(e, device=self.device)[:m]  # (m,)
            layers = [(w[keep], b[keep]) for w, b in layers]
        return SampledModels(layers, self.activation, self.input_norm, self.output_norm,
                             self.target, self.probabilistic)

    def loss(self, out: torch.Tensor, y: torch.Tensor) -> dict[str, torch.Tensor]:
        """Training loss of raw outputs ``out: (E, b, out)`` against ``y: (E, b, d)``."""
        raise NotImplementedError

    def train_step(self, x: torch.Tensor, y: torch.Tensor, idx: torch.Tensor) -> dict[str, torch.Tensor]:
        xb, yb = x[idx], y[idx]  # (E, b, in), (E, b, d): each member its own minibatch
        out = ensemble_forward(xb, self.layers(), self.activation)  # (E, b, out)
        losses = self.loss(out, yb)
        opt = self.optimizer
        opt.zero_grad(set_to_none=True)
        losses["loss"].backward()
        self.clip_gradients()
        opt.step()
        return {k: v.detach() for k, v in losses.items()}


class Ensemble(EnsembleContract, StaticEnsemble):
    """E deterministic MLPs trained on the mean squared error (MAX / Disagreement / ICM's model).

    Paper settings: chain E=5, 4 x 256 tanh; continuous E=32, 4 x 512 ReLU [supp].
    Arguments: those of :class:`~hx.models.base.DynamicsModel`.
    """

    def loss(self, out: torch.Tensor, y: torch.Tensor) -> dict[str, torch.Tensor]:
        """MSE, averaged over members, batch and dimensions."""
        return {"loss": (out - y).pow(2).mean()}
