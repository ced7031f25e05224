"""The paper's hypernetwork: one small generator per layer of the dynamics net, trained by SVGD.

A model is a draw ``z ~ N(0, I)`` per target layer (or one draw shared by all layers, as the
authors' code does); a batch of m draws gives m models [supp]. The generator is trained by amortized
SVGD in function space (main text eq. 4; docs/methods.md section 1). The authors' own choices are
options (docs/generator_authors.md) composed by ``model=generator_authors``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

from hx.models.base import DynamicsModel
from hx.models.contracts import GeneratorContract
from hx.models.generator_steps import SVGDSteps
from hx.models.layers import (
    ensemble_forward,
    get_activation,
    init_linear_,
    init_orthogonal_,
    layer_dims,
    make_ensemble_params,
)
from hx.models.sampled_models import SampledModels

# Defaults of the SVGD balance [ours], measured on the 1-D gap toy of tests/test_models.py
# (x in [-2,-1] U [1,2], y = sin x, target net 1-64-64-1 ReLU, m=16, batch 64, lr 3e-3, 500 steps,
# 6 seeds): alpha=0.03 raised the models' variance in the gap 2.3-3.0x and beyond the data 2.4-7.2x
# over alpha=0, at a held-out MSE (normalized) of 0.001-0.018 vs 0.001-0.009; alpha=0.01 gave only
# 1.3-1.7x; alpha=0.1 hurt the fit. With log p = -beta * MSE both SVGD terms scale as 1/(n d), so the
# batch size does not shift the balance; the spread kept on the data grows with alpha/beta (about
# alpha/beta in normalized units on the toy, more with more output dims and more models).
DEFAULT_REPULSION = 3e-2
DEFAULT_LIKELIHOOD_SCALE = 1.0
PAIRED = ("paired", "paired_repel")  # the variants of the authors' two-draw step, one minibatch per model


class Generator(GeneratorContract, SVGDSteps, DynamicsModel):
    """Hypernetwork over the weights of the dynamics MLP ``in -> hidden_sizes -> d``.

    Target layer l with shape (in_l, out_l) has its own generator
    ``z (z_dim) -> 64 ReLU -> 64 ReLU -> in_l*out_l + out_l``; the hidden parts of all L generators run
    as one batched network, the output heads (of different widths) one per layer.

    Args:
        z_dim: dimension of each layer's noise draw.
        generator_hidden: hidden widths of each layer generator.
        z_sharing: ``"per_layer"`` (the supplement: an independent z for each layer generator) or
            ``"shared"`` (the authors' code: one z per model, fed to all L layer generators).
        generator_activation: the generators' hidden activation, ``"relu"`` (the supplement) or
            ``"leaky_relu"`` (the authors', slope 0.01).
        generator_bias: whether the generators' own linear layers have biases (the authors': none).
            The generated target layers have biases either way.
        generator_init: ``"torch"`` (``nn.Linear``'s init of the hidden layers; heads scaled so that
            generated weights start at about an ``nn.Linear`` init's spread) or ``"orthogonal"``
            (the authors' ``orthogonal_init``: every generator weight matrix orthogonal, gain 1, the
            biases, where there are any, as ``nn.Linear`` leaves them and zero on the heads).
        bandwidth: the SVGD kernel's bandwidth rule in every variant: ``"median"`` (h = the median
            squared distance) or ``"median_log"`` (h = median / log m, the authors' kernels.py).
        repulsion: alpha, the weight of SVGD's repulsive term; 0 switches it off.
        likelihood_scale: beta in ``log p_i = -beta * MSE(f_i)`` on the minibatch. Only the ratio
            ``repulsion / likelihood_scale`` matters much: both terms scale alike with the batch.
        prior_points: ``"none"`` (the supplement's SVGD on the minibatch only) or ``"domain"``: every
            step also runs SVGD on the env's whole input set (:meth:`set_input_domain`) towards a
            zero-mean Gaussian prior on the predictions, ``log p0_i = -prior_scale * MSE(f_i, 0)``,
            with repulsion ``prior_repulsion`` [ours; the function-space prior of fSVGD, Wang et al.
            2019]. It keeps the models apart where there is no data, which plain amortized SVGD does
            not: its shared generator collapses the spread off the data with the spread on it
            (measured on the chain: docs/chain.md). The domain holds every input the data can
            have, so the repulsion acts there and ``repulsion`` (on the minibatch) is unused: with
            both, the minibatch repulsion kept the visited spread 13x higher on the chain.
        prior_repulsion: alpha of the SVGD step on the domain points.
        prior_scale: beta0, the prior's precision relative to the likelihood's beta.
        svgd: ``"amortized"`` (the above: the supplement's step, with the domain prior as an extra
            step when asked), ``"paired"`` (the authors' code, :meth:`_paired_step`: the kernel
            between two independent draws, each model its own minibatch; ``repulsion`` and
            ``likelihood_scale`` as in the amortized step; the authors descend on the SVGD sum, so
            its kernel term attracts the models to each other), ``"paired_repel"`` (the same step
            with SVGD's repelling sign) or ``"functional"``: function-space SVGD (Wang et al. 2019) with one
            kernel on a measurement set (the minibatch and ``measurement_points`` further inputs) and
            the posterior's score there: the prior ``N(0, prior_std^2)`` on every normalized
            prediction plus the Gaussian likelihood ``N(y, noise_std^2)`` of the minibatch scaled by
            N / n (dataset size over batch size), so the posterior settles on what the data says
            where there is data, keeps the prior's spread where there is none, and does so on any
            env (docs/methods.md section 1). ``likelihood_scale`` and ``prior_*`` are not used then.
        noise_std: the likelihood's std in normalized output units (functional).
        prior_std: the prior's std of a normalized prediction (functional).
        measurement: where the functional variant's extra inputs come from: ``"box"`` (uniform in the
            buffer's normalized range widened by ``box_margin`` of its width on each side; any env) or
            ``"domain"`` (the env's whole finite input set, discrete envs).
        measurement_points: how many extra inputs a ``box`` step draws.
        box_margin: the widening of the box, as a fraction of the data's range per input dimension.
        kernel: the functional step's kernel: ``"joint"`` (one RBF kernel on the predictions at all
            the points, as fSVGD) or ``"pointwise"`` (one per point, batched; see
            :func:`~hx.models.svgd.svgd_from_score`).
        likelihood: where the functional step takes the likelihood's score: ``"minibatch"`` (on the
            minibatch, scaled by N / n: an unbiased estimate) or ``"domain"`` (exact, on every
            transition at once: with a finite input set every data input is one of the domain
            points, so the sum over the N transitions is, per point, its count times the Gaussian
            score at the mean of its targets; needs ``measurement="domain"``).
        **kwargs: those of :class:`~hx.models.base.DynamicsModel`; ``ensemble_size`` is m, the number
            of models drawn per SVGD step and by default in ``sample``.
    """

    def __init__(self, *, z_dim: int = 32, generator_hidden: Sequence[int] = (64, 64),
                 repulsion: float = DEFAULT_REPULSION,
                 likelihood_scale: float = DEFAULT_LIKELIHOOD_SCALE, prior_points: str = "none",
                 prior_repulsion: float = 1e-3, prior_scale: float = 0.1, svgd: str = "amortized",
                 noise_std: float = 0.1, prior_std: float = 1.0, measurement: str = "box",
                 measurement_points: int = 64, box_margin: float = 0.5, kernel: str = "joint",
                 likelihood: str = "minibatch", z_sharing: str = "per_layer",
                 generator_activation: str = "relu", generator_bias: bool = True,
                 generator_init: str = "torch", bandwidth: str = "median", **kwargs):
        self.check_params(dict(z_dim=z_dim, generator_hidden=generator_hidden, repulsion=repulsion,
                               likelihood_scale=likelihood_scale, prior_points=prior_points,
                               prior_repulsion=prior_repulsion, prior_scale=prior_scale, svgd=svgd,
                               noise_std=noise_std, prior_std=prior_std, measurement=measurement,
                               measurement_points=measurement_points, box_margin=box_margin,
                               kernel=kernel, likelihood=likelihood, z_sharing=z_sharing,
                               generator_activation=generator_activation, generator_bias=generator_bias,
                               generator_init=generator_init, bandwidth=bandwidth))
        self.svgd = svgd  # read by num_streams in the base constructor
        super().__init__(**kwargs)
        self.z_sharing, self.generator_activation = z_sharing, generator_activation
        self.generator_bias, self.generator_init, self.bandwidth = generator_bias, generator_init, bandwidth
        self.measurement, self.kernel, self.likelihood = measurement, kernel, likelihood
        self._counts: tuple[int, torch.Tensor, torch.Tensor] | None = None  # (N, (P,) counts, (P, d) mean targets)
        self.noise_std, self.prior_std = float(noise_std), float(prior_std)
        self.measurement_points, self.box_margin = int(measurement_points), float(box_margin)
        generator_hidden = list(generator_hidden)
        self.prior_points = prior_points
        self.prior_repulsion, self.prior_scale = float(prior_repulsion), float(prior_scale)
        self.z_dim, self.generator_hidden = z_dim, generator_hidden
        self.repulsion, self.likelihood_scale = float(repulsion), float(likelihood_scale)
        self.shapes = layer_dims(self.in_dim, self.hidden_sizes, self.out_dim)  # target net, L layers
        n_layers, width = len(self.shapes), generator_hidden[-1]
        # Hidden part of the L generators, stacked: (L, z_dim, 64), (L, 64, 64), biases (L, 1, .)
        # (an empty list without generator_bias).
        self.hidden_weights, self.hidden_biases = make_ensemble_params(
            n_layers, layer_dims(z_dim, generator_hidden[:-1], width), self.device)
        if not generator_bias:
            self.hidden_biases = nn.ParameterList()
        # Output heads, one per target layer, its weights' part (64, in_l*out_l) and its biases'
        # part (64, out_l) apart: one head of in_l*out_l + out_l outputs, stored in two so that
        # neither the forward splits its output nor the backward concatenates the gradients.
        self.head_weights = nn.ParameterList(
            nn.Parameter(torch.empty(width, i * o, device=self.device)) for i, o in self.shapes)
        self.head_biases = nn.ParameterList(
            nn.Parameter(torch.empty(i * o, device=self.device)) for i, o in self.shapes if generator_bias)
        self.bias_head_weights = nn.ParameterList(
            nn.Parameter(torch.empty(width, o, device=self.device)) for _, o in self.shapes)
        self.bias_head_biases = nn.ParameterList(
            nn.Parameter(torch.empty(o, device=self.device)) for _, o in self.shapes if generator_bias)
        self.reset_parameters()

    @staticmethod
    def _or_none(biases: nn.ParameterList, n: int) -> list[torch.Tensor | None]:
        """The n biases of a list, or n Nones where the generator has no biases."""
        return list(biases) if len(biases) else [None] * n

    def num_streams(self) -> int:
        """1: SVGD compares all models on one shared minibatch; m for ``svgd="paired"`` and
        ``"paired_repel"``, whose models each draw their own minibatch (the authors' code)."""
        return self.ensemble_size if self.svgd in PAIRED else 1

    @torch.no_grad()
    def reset_parameters(self) -> None:
        """``nn.Linear`` init of the hidden part; heads scaled so generated weights start at about
        the spread of an ``nn.Linear`` init of the target layer (std 1/sqrt(3 in_l)), zero mean.
        ``generator_init="orthogonal"``: then every weight matrix orthogonal (the heads' weights
        and bias-generating parts as one matrix), the heads' biases zero."""
        hidden_biases = self._or_none(self.hidden_biases, len(self.hidden_weights))
        hidden = list(zip(self.hidden_weights, hidden_biases, strict=True))
        for w, b in hidden:
            init_linear_(w, b)
            if self.generator_init == "orthogonal":
                init_orthogonal_(w)  # (L, in, out): each layer generator's matrix
        heads = list(
            zip(self.shapes, self.head_weights, self._or_none(self.head_biases, len(self.shapes)),
                self.bias_head_weights, self._or_none(self.bias_head_biases, len(self.shapes)), strict=True)
        )
        if self.generator_init == "orthogonal":
            for (_, out), w, b, bw, bb in heads:
                whole = torch.empty(w.shape[0], w.shape[1] + out, device=self.device)  # (64, in*out + out)
                init_orthogonal_(whole)
                w.copy_(whole[:, :-out])
                bw.copy_(whole[:, -out:])
                for bias in (b, bb):
                    if bias is not None:
                        bias.zero_()
            return
        h = self._hidden(torch.randn(len(self.shapes), 256, self.z_dim, device=self.device))
        h_sq = h.pow(2).sum(-1).mean(-1).clamp_min(1e-12)  # (L,) E||h||^2 per layer generator
        for ((fan_in, out), w, b, bw, bb), hsq in zip(heads, h_sq, strict=True):
            bound = 1.0 / math.sqrt(fan_in * float(hsq))  # Var(generated) = E||h||^2 bound^2 / 3
            whole = torch.empty(w.shape[0], w.shape[1] + out, device=self.device).uniform_(-bound, bound)
            w.copy_(whole[:, :-out])  # the same draws as one (64, in*out + out) head
            bw.copy_(whole[:, -out:])
            for bias in (b, bb):
                if bias is not None:
                    bias.zero_()

    def _hidden(self, z: torch.Tensor) -> torch.Tensor:
        """(L, m, z_dim) noise -> (L, m, 64) last hidden features of every layer generator."""
        layers = list(
            zip(self.hidden_weights, self._or_none(self.hidden_biases, len(self.hidden_weights)), strict=True)
        )
        act = self.generator_activation
        return get_activation(act)(ensemble_forward(z, layers, act))

    def codes(self, m: int) -> torch.Tensor:
        """(L, m, z_dim) fresh codes of m models: one z per layer generator (``per_layer``) or one
        per model, the same for all L layer generators (``shared``)."""
        n_layers = len(self.shapes)
        if self.z_sharing == "shared":
            return torch.randn(1, m, self.z_dim, device=self.device).expand(n_layers, m, self.z_dim)
        return torch.randn(n_layers, m, self.z_dim, device=self.device)

    def generate(self, m: int) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Weights of m fresh models, differentiable w.r.t. the generator.

        Returns:
            Per target layer ``(W: (m, in, out), b: (m, 1, out))``.
        """
        feats = self._hidden(self.codes(m)).unbind(0)  # L x (m, 64)
        layers = []
        n_layers = len(self.shapes)
        heads = zip(self.shapes, feats, self.head_weights, self._or_none(self.head_biases, n_layers),
                    self.bias_head_weights, self._or_none(self.bias_head_biases, n_layers), strict=True)
        for (i, o), h, w, b, bw, bb in heads:
            wf = h @ w if b is None else torch.addmm(b, h, w)  # (m, i*o)
            bf = h @ bw if bb is None else torch.addmm(bb, h, bw)  # (m, o)
            layers.append((wf.view(m, i, o), bf.view(m, 1, o)))
        return layers

    def sample(self, m: int | None = None) -> SampledModels:
        """m freshly generated models (default ``ensemble_size``), detached from the generator."""
        m = self.ensemble_size if m is None else m
        if not (isinstance(m, int) and m >= 1):
            raise ValueError(f"m must be an int >= 1, got {m!r}")
        with torch.no_grad():
            layers = self.generate(m)
        return SampledModels(
            layers, self.activation, self.input_norm, self.output_norm, self.target, probabilistic=False
        )

    def fit(self, obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> dict[str, float]:
        self._counts = None  # the per-point counts of likelihood="domain" are of this fit's data
        return super().fit(obs, act, next_obs)
