"""Random network distillation (Burda et al. 2018) [supp A.3]: novelty without a dynamics model."""
from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence

import torch
from torch import nn

from hx.core.utils import make_adam, resolve_device
from hx.models.fitted_state import FittedState
from hx.models.layers import get_activation
from hx.models.minibatch_indices import IndexSampler
from hx.models.normalizer import Standardizer
from hx.models.prediction import Prediction
from hx.models.schedule import FitSchedule, Refitted
from hx.rewards.base import IntrinsicReward
from hx.rewards.contracts import RNDContract

# the fit schedule when none is given: one minibatch step per env step, as Burda et al. update the
# predictor along with the policy (conf/reward/rnd.yaml says the same)
DEFAULT_FIT = FitSchedule(every=1, epochs=None, steps=1, batch_size=256)

# init gain of the hidden layers per activation (orthogonal init, as in Burda et al.'s code), one for
# each that RND's contract accepts (hx.rewards.contracts.RND_ACTIVATIONS)
_GAINS = {"relu": math.sqrt(2.0), "swish": math.sqrt(2.0), "tanh": 5.0 / 3.0}


class MLP(nn.Module):
    """A plain MLP ``in -> hidden... -> out`` with orthogonal weights and zero biases.

    Hidden layers get the activation's gain (relu / swish: sqrt 2, tanh: 5/3), the output layer
    gain 1, so that the output of a random net has a scale of order 1 whatever its depth.
    """

    def __init__(self, in_dim: int, hidden_sizes: Sequence[int], out_dim: int, activation: str):
        super().__init__()
        dims = [in_dim, *hidden_sizes, out_dim]
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in itertools.pairwise(dims))
        self.activation = activation
        self.reset_parameters()

    def reset_parameters(self) -> None:
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            assert isinstance(layer, nn.Linear)
            nn.init.orthogonal_(layer.weight, gain=1.0 if i == last else _GAINS[self.activation])
            nn.init.zeros_(layer.bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(..., in) -> (..., out)."""
        act = get_activation(self.activation)
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            x = layer(x)
            if i < last:
                x = act(x)
        return x


class RND(RNDContract, FittedState, Refitted, nn.Module, IntrinsicReward):
    """``r(s') = mean_k (g_hat(n(s')) - g(n(s')))_k^2``: a fixed random target net g, a trained g_hat.

    ``g, g_hat: R^d -> R^k`` are MLPs of the same shape, initialized independently; g is frozen
    (``requires_grad=False``, but in ``state_dict``), g_hat is trained by :meth:`fit` to match g
    on the visited next states. ``n`` standardizes observations with statistics refit on all of
    ``next_obs`` at each fit and clips them to ``[-obs_clip, obs_clip]`` (Burda et al. normalize
    and clip to 5); before the first fit ``n`` is the identity (then the clip), so the reward is
    defined from the first step.

    The reward is the squared error averaged (not summed) over the k outputs, as in Burda et al.'s
    code, so its scale does not depend on ``out_dim``; the supplement's ``||.||^2`` is k times it. The
    training loss is the same quantity averaged over the minibatch. Burda et al. also divide the
    reward by a running std of the intrinsic return; that is left to the policy side.

    The reward needs no dynamics model (``needs_model = False``: it is called with ``pred=None``,
    which it ignores) and only ``s'``; :meth:`fit` takes the dynamics models' signature so that
    the experiment loop refits it like a model, every :attr:`fit_every` env steps.

    Args:
        obs_dim: observation dimension d.
        device: ``"cpu"``, ``"cuda"``, ``"auto"``, ...
        hidden_sizes: hidden widths of both nets.
        out_dim: k, the embedding size.
        activation: hidden activation, ``relu``, ``tanh`` or ``swish``.
        lr: Adam learning rate of g_hat.
        fit: a :class:`~hx.models.base.FitSchedule` or a mapping of its fields: ``every`` env
            steps between fits, ``steps`` (or ``epochs``) of gradient descent per fit on
            minibatches of ``batch_size`` (one shared stream; the stream continues across fits),
            ``from_scratch`` re-initializes g_hat (never g) and its optimizer before each fit,
            ``bootstrap`` samples the fit's data with replacement. None: :data:`DEFAULT_FIT`
            (every 1, steps 1, batch 256); a mapping fills missing keys from FitSchedule's own
            defaults.
        obs_clip: clip of the standardized observations; None for no clip.
    """

    def __init__(self, *, obs_dim: int, device: str | torch.device = "cpu",
                 hidden_sizes: Sequence[int] = (256, 256), out_dim: int = 64,
                 activation: str = "relu", lr: float = 1e-4,
                 fit: FitSchedule | Mapping | None = None, obs_clip: float | None = 5.0):
        super().__init__()
        hidden_sizes = list(hidden_sizes)
        self.check_params(dict(obs_dim=obs_dim, hidden_sizes=hidden_sizes, out_dim=out_dim, activation=activation,
                               lr=lr, obs_clip=obs_clip))
        self.obs_dim, self.out_dim = obs_dim, out_dim
        self.hidden_sizes, self.activation = hidden_sizes, activation
        self.lr = float(lr)
        self.obs_clip = None if obs_clip is None else float(obs_clip)
        self.schedule = dataclasses.replace(DEFAULT_FIT) if fit is None else FitSchedule.create(fit)
        self.device = resolve_device(device)
        self.obs_norm = Standardizer(obs_dim, device=self.device)
        self.target = MLP(obs_dim, hidden_sizes, out_dim, activation).to(self.device)  # g, fixed
        self.target.requires_grad_(False)
        self.predictor = MLP(obs_dim, hidden_sizes, out_dim, activation).to(self.device)  # g_hat
        self.index_sampler = IndexSampler(1, self.schedule.batch_size, self.schedule.bootstrap, self.device)
        self._optimizer: torch.optim.Optimizer | None = None

    # ---- the optimizer ---------------------------------------------------------------------
    def _make_optimizer(self) -> torch.optim.Optimizer:
        """Adam over g_hat's parameters (``optimizer`` builds it on first use, hx.models.schedule.Refitted)."""
        return make_adam(self.predictor.parameters(), self.lr, decoupled=False)

    # ---- the reward ------------------------------------------------------------------------
    def _inputs(self, obs: torch.Tensor) -> torch.Tensor:
        """(..., d) env units -> (..., d) standardized and clipped."""
        x = self.obs_norm.normalize(obs)
        return x if self.obs_clip is None else x.clamp(-self.obs_clip, self.obs_clip)

    def errors(self, next_obs: torch.Tensor) -> torch.Tensor:
        """(..., d) env units -> (...) ``mean_k (g_hat - g)^2``, with gradients into g_hat."""
        x = self._inputs(next_obs)
        return (self.predictor(x) - self.target(x)).square().mean(dim=-1)

    def _as_obs(self, name: str, t) -> torch.Tensor:
        t = torch.as_tensor(t).to(device=self.device, dtype=torch.float32)
        if t.ndim < 1 or t.shape[-1] != self.obs_dim:
            raise ValueError(f"rnd: {name} must have shape (B, {self.obs_dim}), got {tuple(t.shape)}")
        return t

    @torch.no_grad()
    def __call__(self, pred: Prediction | None = None, next_obs: torch.Tensor | None = None) -> torch.Tensor:
        """The novelty of ``next_obs`` under the current normalizer and g_hat, without gradients.

        Args:
            pred: ignored (RND reads no dynamics model); None.
            next_obs: (B, d) next observations, env units (any leading dims are kept).

        Returns:
            (B,) float32 rewards on the RND's device.
        """
        if next_obs is None:
            raise ValueError("RND: needs the observed next observation next_obs")
        return self.errors(self._as_obs("next_obs", next_obs))

    # ---- training --------------------------------------------------------------------------
    def fit(self, obs, act, next_obs) -> dict[str, float]:
        """Refit the observation normalizer on ``next_obs``, then train g_hat as the schedule says.

        Args:
            obs: (N, d) and act: (N, act_dim): ignored (the dynamics models' signature).
            next_obs: (N, d) visited next observations, env units.

        Returns:
            ``{"loss": mean training loss over the fit's steps, "steps": number of steps}``.
        """
        x = self._as_obs("next_obs", next_obs)
        if x.ndim != 2 or x.shape[0] == 0:
            raise ValueError(f"rnd: next_obs must have shape (N>=1, {self.obs_dim}), got {tuple(x.shape)}")
        self.obs_norm.fit(x)
        if self.schedule.from_scratch:
            self.predictor.reset_parameters()
            self._optimizer = None
        xn = self._inputs(x)  # (N, d), normalized once for the whole fit
        return self.schedule.run(self.index_sampler, x.shape[0], lambda idx: self._train_step(xn[idx[0]]))

    def _train_step(self, xb: torch.Tensor) -> dict[str, torch.Tensor]:
        """One Adam step of g_hat towards g on the (b, d) normalized minibatch ``xb``."""
        with torch.no_grad():
            target = self.target(xb)  # (b, k)
        loss = (self.predictor(xb) - target).square().mean()
        opt = self.optimizer
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        return {"loss": loss.detach()}

    def extra_repr(self) -> str:
        return (f"obs_dim={self.obs_dim}, out_dim={self.out_dim}, hidden_sizes={self.hidden_sizes}, "
                f"activation={self.activation!r}, lr={self.lr}, obs_clip={self.obs_clip}")
