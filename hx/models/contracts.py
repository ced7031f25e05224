"""The contracts of the dynamics models: what each model class declares for start-up validation
(its parameters' rules, ``probabilistic``, what it needs of the env), without torch.

Each model class of conf/model/ inherits its contract from here (``Ensemble(EnsembleContract, ...)``),
and validation reads the contract alone (hx.core.contracts): a refused ``model.*`` prints before torch
is imported. The names of the choices the rules accept (activations, inits, SVGD variants, kernels)
are written here once and imported by the modules that implement them.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from hx.core.params import Declared, Flag, Int, Num, OneOf, Rule, Sizes, refuse
from hx.models.schedule import FitSchedule

#: the hidden activations of a model's members (hx.models.layers.ACTIVATIONS: their functions)
ACTIVATION_NAMES = ("tanh", "relu", "swish", "leaky_relu")
#: ``"torch"`` (nn.Linear's init) or ``"max"`` (MAX's ensemble layers; hx.models.layers.init_layers_)
INITS = ("torch", "max")
TARGETS = ("delta", "next_state")
#: the generator's choices (hx.models.generator), the SVGD kernel's and its bandwidth's (hx.models.svgd)
PRIOR_POINTS = ("none", "domain")
SVGD_VARIANTS = ("amortized", "functional", "paired", "paired_repel")
Z_SHARING = ("per_layer", "shared")
GENERATOR_ACTIVATIONS = ("relu", "leaky_relu")
GENERATOR_INITS = ("torch", "orthogonal")
MEASUREMENTS = ("box", "domain")
LIKELIHOODS = ("minibatch", "domain")
KERNELS = ("joint", "pointwise")
BANDWIDTHS = ("median", "median_log")


class ModelContract(Declared):
    """What every dynamics model declares (:class:`hx.models.base.DynamicsModel` has its arguments).

    Attributes:
        probabilistic: it predicts variances (a reward with ``needs_variance`` needs one).
    """

    probabilistic: ClassVar[bool] = False
    GROUP = "model"
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "obs_dim": Int(1), "act_dim": Int(0), "ensemble_size": Int(1), "hidden_sizes": Sizes(),
        "activation": OneOf(*ACTIVATION_NAMES), "target": OneOf(*TARGETS), "normalize": Flag(),
        "lr": Num(low=0), "weight_decay": Num(low=0, closed=True), "decoupled_weight_decay": Flag(),
        "grad_clip": Num(low=0, optional=True), "init": OneOf(*INITS)}
    NESTED: ClassVar[Mapping[str, type[Declared]]] = {"fit": FitSchedule}  # model.fit.*: the refit schedule's own rules

    @classmethod
    def check_env(cls, params: Mapping, *, family: str, env: str) -> None:
        """Raise :class:`hx.core.params.ConfigError` when these parameters cannot work on the env
        (``family`` ``"discrete"`` or ``"continuous"``); by default every env is fine."""


class EnsembleContract(ModelContract):
    """``model=ensemble``: E deterministic MLPs (:class:`hx.models.ensemble.Ensemble`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.models.ensemble.Ensemble"


class MaxEnsembleContract(ModelContract):
    """``model=max_ensemble``: MAX's Gaussian members (:class:`hx.models.max_ensemble.MaxEnsemble`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.models.max_ensemble.MaxEnsemble"
    probabilistic = True


class GeneratorContract(ModelContract):
    """``model=generator``: the SVGD hypernetwork (:class:`hx.models.generator.Generator`, whose
    docstring says what each parameter does)."""

    IMPLEMENTATION: ClassVar[str] = "hx.models.generator.Generator"
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "z_dim": Int(1), "generator_hidden": Sizes(), "repulsion": Num(low=0, closed=True),
        "likelihood_scale": Num(low=0), "prior_points": OneOf(*PRIOR_POINTS),
        "prior_repulsion": Num(low=0, closed=True), "prior_scale": Num(low=0),
        "svgd": OneOf(*SVGD_VARIANTS), "noise_std": Num(low=0), "prior_std": Num(low=0),
        "measurement": OneOf(*MEASUREMENTS), "measurement_points": Int(1),
        "box_margin": Num(low=0, closed=True), "kernel": OneOf(*KERNELS),
        "likelihood": OneOf(*LIKELIHOODS), "z_sharing": OneOf(*Z_SHARING),
        "generator_activation": OneOf(*GENERATOR_ACTIVATIONS), "generator_bias": Flag(),
        "generator_init": OneOf(*GENERATOR_INITS), "bandwidth": OneOf(*BANDWIDTHS)}

    @classmethod
    def check_params(cls, params, group: str | None = None) -> None:
        """Each declared rule, then: the exact likelihood sums on the domain points, so it needs them."""
        super().check_params(params, group)
        if (params.get("svgd") == "functional" and params.get("likelihood") == "domain"
                and params.get("measurement") != "domain"):
            refuse(f"{cls.GROUP if group is None else group}.likelihood", "domain",
                   "the likelihood is summed on the domain points, so it needs model.measurement=domain "
                   "(a finite env); use model.likelihood=minibatch")

    @classmethod
    def check_env(cls, params, *, family: str, env: str) -> None:
        functional = params.get("svgd") == "functional"
        if params.get("prior_points") == "domain" and family != "discrete" and not functional:
            refuse("model.prior_points", "domain", f"domain needs an env with a finite set of inputs (the chain), "
                                                   f"and env={env} is continuous; use model.prior_points=none")
        if functional and params.get("measurement") == "domain" and family != "discrete":
            refuse("model.measurement", "domain", f"domain needs an env with a finite set of inputs (the chain), "
                                                  f"and env={env} is continuous; use model.measurement=box")
