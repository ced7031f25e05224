"""What every dynamics model shares: arguments, normalization, the refit schedule, the optimizer."""
from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import torch
from torch import nn

from hx.core.utils import make_adam, resolve_device
from hx.models.contracts import ModelContract
from hx.models.fitted_state import FittedState
from hx.models.minibatch_indices import IndexSampler
from hx.models.normalizer import Standardizer
from hx.models.sampled_models import SampledModels
from hx.models.schedule import FitSchedule, Refitted


class DynamicsModel(ModelContract, FittedState, Refitted, nn.Module, ABC):
    """Base of the dynamics models: E functions of ``(s, a)`` predicting the next state.

    The networks see normalized ``cat(s, a)`` and predict the normalized target: the state delta
    ``s' - s`` (``target="delta"``, [max]) or ``s'`` itself (``"next_state"``).

    Args:
        obs_dim: state dimension d.
        act_dim: action dimension.
        ensemble_size: E, the number of members (for the generator: models per SVGD step and the
            default size of ``sample``).
        hidden_sizes: widths of the hidden layers of each member.
        activation: hidden activation, one of ``tanh``, ``relu``, ``swish``, ``leaky_relu`` (slope 0.01).
        target: ``"delta"`` or ``"next_state"``.
        normalize: standardize inputs and targets with statistics refit at each ``fit``.
        lr: Adam learning rate.
        weight_decay: weight decay.
        decoupled_weight_decay: True (default): AdamW, which shrinks weights by ``lr * wd`` per step;
            False: Adam's coupled L2 (``wd * w`` added to the gradient), which drives every weight
            that gets no data gradient to ~0 at a rate of ~lr per step (docs/methods.md section 1).
        fit: the refit schedule, a :class:`FitSchedule` or a mapping of its fields.
        grad_clip: clip every gradient element to ``[-grad_clip, grad_clip]`` before each step
            (MAX's ``clip_grad_value_``, 5 in its code); None: no clipping (the supplement).
        init: ``"torch"`` (``nn.Linear``'s uniform init) or ``"max"`` (MAX's ensemble layers:
            Xavier / Kaiming weights, zero biases); the generator's weights come from its
            generators, which are always initialized as ``nn.Linear``.
        device: ``"cpu"``, ``"cuda"``, ``"auto"``, ...
    """

    # What it declares (probabilistic, PARAMS, NESTED, check_env) is its contract: hx.models.contracts.

    def __init__(self, *, obs_dim: int, act_dim: int, ensemble_size: int,
                 hidden_sizes: Sequence[int], activation: str = "relu", target: str = "delta",
                 normalize: bool = True, lr: float = 1e-4, weight_decay: float = 1e-5,
                 decoupled_weight_decay: bool = True,
                 fit: FitSchedule | Mapping | None = None, grad_clip: float | None = None,
                 init: str = "torch", device: str | torch.device = "cpu"):
        super().__init__()
        hidden_sizes = list(hidden_sizes)
        self.check_params(dict(obs_dim=obs_dim, act_dim=act_dim, ensemble_size=ensemble_size,
                               hidden_sizes=hidden_sizes, activation=activation, target=target, lr=lr,
                               weight_decay=weight_decay, grad_clip=grad_clip, init=init))
        self.grad_clip = None if grad_clip is None else float(grad_clip)
        self.init = init
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.in_dim, self.out_dim = obs_dim + act_dim, obs_dim
        self.ensemble_size = ensemble_size
        self.hidden_sizes = hidden_sizes
        self.activation = activation
        self.target = target
        self.normalize = bool(normalize)
        self.lr, self.weight_decay = float(lr), float(weight_decay)
        self.decoupled_weight_decay = bool(decoupled_weight_decay)
        self.schedule = FitSchedule.create(fit)
        self.device = resolve_device(device)
        self.input_norm = Standardizer(self.in_dim, device=self.device)  # of cat(s, a)
        self.output_norm = Standardizer(self.out_dim, device=self.device)  # of the target
        self.index_sampler = IndexSampler(self.num_streams(), self.schedule.batch_size,
                                          self.schedule.bootstrap, self.device)
        self._optimizer: torch.optim.Optimizer | None = None
        self.domain: torch.Tensor | None = None  # (P, in) the env's whole input set, if it has one

    # ---- what a family defines -------------------------------------------------------------
    def num_streams(self) -> int:
        """Independent minibatch streams: E (each member its own), or 1 (shared minibatch)."""
        return self.ensemble_size

    @abstractmethod
    def reset_parameters(self) -> None:
        """Re-initialize all trainable weights."""

    @abstractmethod
    def sample(self, m: int | None = None) -> SampledModels:
        """m models (default ``ensemble_size``) to query; see :class:`SampledModels`."""

    @abstractmethod
    def train_step(self, x: torch.Tensor, y: torch.Tensor, idx: torch.Tensor) -> dict[str, torch.Tensor]:
        """One gradient step on the minibatches ``x[idx], y[idx]``.

        Args:
            x: (N, in) normalized inputs; y: (N, d) normalized targets.
            idx: (S, b) minibatch indices, one row per stream.

        Returns:
            Detached scalar tensors; ``"loss"`` at least.
        """

    # ---- shared machinery ------------------------------------------------------------------
    def _make_optimizer(self) -> torch.optim.Optimizer:
        """Adam(W) over all parameters (``optimizer`` builds it on first use, hx.models.schedule.Refitted)."""
        return make_adam(self.parameters(), self.lr, self.weight_decay, self.decoupled_weight_decay)

    def clip_gradients(self) -> None:
        """Clip every gradient element to +-``grad_clip`` (when set), before the optimizer's step."""
        if self.grad_clip is not None:
            torch.nn.utils.clip_grad_value_(self.parameters(), self.grad_clip)

    def _data(self, obs, act, next_obs) -> tuple[torch.Tensor, torch.Tensor]:
        """(N, in) inputs and (N, d) targets, in env units, on the model's device."""
        obs, act, next_obs = (torch.as_tensor(t).to(device=self.device, dtype=torch.float32)
                              for t in (obs, act, next_obs))
        n = obs.shape[0]
        for name, t, dim in (("obs", obs, self.obs_dim), ("act", act, self.act_dim),
                             ("next_obs", next_obs, self.obs_dim)):
            if t.ndim != 2 or t.shape != (n, dim):
                raise ValueError(f"{name} must have shape ({n}, {dim}), got {tuple(t.shape)}")
        y = next_obs - obs if self.target == "delta" else next_obs  # (N, d)
        return torch.cat([obs, act], dim=1), y

    def state_statistics(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The (d,) mean and std of the states the model was last fit on: the state part of its input
        normalizer (mean 0, std 1 before the first fit or with ``normalize=false``). MAX normalizes
        its exploration agent's states with these (hx.sb3.explore_sac)."""
        return self.input_norm.mean[: self.obs_dim].clone(), self.input_norm.std[: self.obs_dim].clone()

    def set_input_domain(self, obs: torch.Tensor, act: torch.Tensor) -> None:
        """Give the env's whole input set, where it is finite: (P, obs_dim) and (P, act_dim) in env
        units (on the chain every one-hot state with every one-hot action). The generator's
        ``prior_points="domain"`` reads it; the other models ignore it."""
        x, _ = self._data(obs, act, obs)
        self.domain = x  # (P, in)

    def fit(self, obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> dict[str, float]:
        """One refit on all the data, as the :class:`FitSchedule` says.

        Refits the normalizers on the data first (then they stay frozen until the next call),
        re-initializes weights and optimizer if ``from_scratch``, then runs the gradient steps.

        Args:
            obs: (N, obs_dim); act: (N, act_dim); next_obs: (N, obs_dim), environment units.

        Returns:
            ``{"loss": mean training loss over the refit's steps, "steps": number of steps, ...}``.
        """
        x, y = self._data(obs, act, next_obs)
        if self.normalize:
            self.input_norm.fit(x)
            self.output_norm.fit(y)
        if self.schedule.from_scratch:
            self.reset_parameters()
            self._optimizer = None
        xn, yn = self.input_norm.normalize(x), self.output_norm.normalize(y)
        self.train()
        return self.schedule.run(self.index_sampler, x.shape[0], lambda idx: self.train_step(xn, yn, idx))

    @torch.no_grad()
    def evaluate(self, obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> float:
        """Held-out MSE of the members' mean prediction, in the normalized output space.

        The prediction is the average over ``sample()``'s members of their (mean) outputs; the
        error is averaged over samples and dimensions.
        """
        x, y = self._data(obs, act, next_obs)
        mean, _ = self.sample().predict_normalized(self.input_norm.normalize(x))  # (E, N, d)
        return float((mean.mean(0) - self.output_norm.normalize(y)).pow(2).mean())
