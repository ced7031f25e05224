"""The contracts of the intrinsic rewards: what each reward class declares for start-up validation
(what it needs of the model and the env, its parameters' rules), without torch.

Each reward class of conf/reward/ inherits its contract from here (``ICM(ICMContract, IntrinsicReward)``),
and validation reads the contract alone (hx.core.contracts): a refused pairing prints before torch is
imported. :class:`RewardNormContract` holds the rules of ``policy.reward_norm`` (hx.rewards.normalization).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from hx.core.params import Declared, Int, Num, OneOf, Rule, Sizes
from hx.models.schedule import FitSchedule

#: Where the variance is taken (hx.rewards.variance): ``next_state`` = the predicted next states in
#: environment units (the authors' ``SimpleVarianceUtility`` on MAX's denormalized next-state means);
#: ``output`` = the model's own output space (the normalized state delta for ``target=delta``).
SPACES = ("next_state", "output")
#: RND's hidden activations (hx.rewards.rnd: each with its init gain)
RND_ACTIVATIONS = ("relu", "swish", "tanh")
#: ``policy.reward_norm.kind`` (hx.rewards.normalization)
KINDS = ("none", "return_std")


class RewardContract(Declared):
    """What every intrinsic reward declares, so that a wrong pairing of model and reward fails at
    start-up rather than deep in a run (:class:`hx.rewards.base.IntrinsicReward` computes it).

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
    needs_model: ClassVar[bool] = True
    needs_variance: ClassVar[bool] = False
    needs_next_obs: ClassVar[bool] = False
    min_members: ClassVar[int] = 1
    learns: ClassVar[bool] = False
    label: ClassVar[str] = "reward"
    families: ClassVar[tuple[str, ...]] = ("discrete", "continuous")
    family_reason: ClassVar[str] = ""


class ICMContract(RewardContract):
    """``reward=icm``: the forward model's error on the observed transition (:class:`hx.rewards.icm.ICM`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.rewards.icm.ICM"
    needs_next_obs = True


class JRDContract(RewardContract):
    """``reward=jrd``: MAX's Jensen-Renyi divergence (:class:`hx.rewards.jrd.JRD`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.rewards.jrd.JRD"
    needs_variance = True
    min_members = 2
    PARAMS: ClassVar[Mapping[str, Rule]] = {"decay": Num(low=0, high=1), "max_log_var": Num()}


class JSDContract(RewardContract):
    """``reward=jsd``: the Jensen-Shannon divergence of categorical predictions (:class:`hx.rewards.jsd.JSD`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.rewards.jsd.JSD"
    min_members = 2
    families = ("discrete",)
    family_reason = "reads each member's outputs as logits over the finite next states"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"temperature": Num(low=0)}


class VarianceContract(RewardContract):
    """``reward=variance``: the members' disagreement (:class:`hx.rewards.variance.Variance`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.rewards.variance.Variance"
    min_members = 2
    PARAMS: ClassVar[Mapping[str, Rule]] = {"space": OneOf(*SPACES)}


class RNDContract(RewardContract):
    """``reward=rnd``: random network distillation, with networks of its own (:class:`hx.rewards.rnd.RND`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.rewards.rnd.RND"
    needs_model = False
    needs_next_obs = True
    learns = True
    label = "rnd"
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "obs_dim": Int(1), "hidden_sizes": Sizes(), "out_dim": Int(1), "activation": OneOf(*RND_ACTIVATIONS),
        "lr": Num(low=0), "obs_clip": Num(low=0, optional=True)}
    # reward.fit.*: the refit schedule's own rules
    NESTED: ClassVar[Mapping[str, type[Declared]]] = {"fit": FitSchedule}


class RewardNormContract(Declared):
    """The rules of ``policy.reward_norm`` (:class:`hx.rewards.normalization.RewardNorm`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.rewards.normalization.RewardNorm"  # the dataclass a policy builds from them
    GROUP = "policy.reward_norm"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"kind": OneOf(*KINDS), "gamma": Num(low=0, high=1, closed=True)}
