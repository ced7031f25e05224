"""What hx's SAC agents accept, declared without torch or Stable-Baselines3: the paper's SAC settings
(``sac.*``, ``transfer.agent.*``, ``policy.sac.*``), the rules of MAX's exploration terms
(``policy.agent.*``), of the imagination's choices and of the training log's key, and what SB3's SAC
needs of an env. Start-up validation and the options' contracts read them from here, so that a refused
``sac.*`` prints before torch is imported; hx.sb3.sac_agent, hx.sb3.explore_sac, hx.sb3.imagination_env
and hx.sb3.logger build on them (and re-export ``SACSettings``).
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import ClassVar

from hx.core.params import AnyOf, Declared, Flag, Int, Num, OneOf, Rule, Settings, Sizes

# The one statement of SB3's SAC's requirement on the env; policies, task agents and the transfer read it.
SAC_FAMILIES = ("continuous",)
SAC_NEEDS = "SB3's SAC needs continuous (Box) actions"
SAC_POLICY_REASON = f"trains SAC: {SAC_NEEDS}"  # a SAC-based policy's family_reason (hx.policies.contracts)

#: what MAX's actor penalty reads (hx.sb3.actor_penalty)
PENALTY_FORMS = ("max", "pre_tanh")
#: the imagination's next state and the state a rollout follows (hx.sb3.imagination_env)
NEXT_STATES = ("sample", "mean")
FOLLOW = ("member", "mean")


@dataclass
class SACSettings(Settings):
    """SAC hyper-parameters in the paper's terms (Table 1).

    Attributes:
        learning_rate: Adam step size of actor, critics (and temperature when learned).
        batch_size: minibatch size of each gradient step.
        alpha: entropy temperature (SB3 ``ent_coef``); ``"auto"`` learns it (SB3's default).
        hidden_sizes: widths of the actor's and critics' hidden layers.
        gamma: discount.
        tau: Polyak coefficient of the target critics.
        reward_scale: factor on the reward SB3 sees (SAC v1's reward scale).
        buffer_size: replay capacity in transitions.
    """

    learning_rate: float = 1e-3
    batch_size: int = 4096
    alpha: float | str = 0.02
    hidden_sizes: list[int] = field(default_factory=lambda: [256, 256])
    gamma: float = 0.99
    tau: float = 5e-3
    reward_scale: float = 1.0
    buffer_size: int = 1_000_000

    GROUP = "sac"
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "learning_rate": Num(low=0), "batch_size": Int(1), "alpha": AnyOf(Num(low=0), OneOf("auto")),
        "hidden_sizes": Sizes(), "gamma": Num(low=0, high=1), "tau": Num(low=0, high=1),
        "reward_scale": Num(low=0), "buffer_size": Int(1)}

    @classmethod
    def prepare(cls, kwargs: dict) -> dict:
        if "hidden_sizes" in kwargs:
            kwargs["hidden_sizes"] = [int(h) for h in kwargs["hidden_sizes"]]
        return kwargs


class AgentTermsContract(Declared):
    """The rules of ``policy.agent.*``, MAX's terms of the exploration agent
    (:class:`hx.sb3.explore_sac.AgentTerms` says what each does)."""

    IMPLEMENTATION: ClassVar[str] = "hx.sb3.explore_sac.AgentTerms"  # the dataclass a policy builds from them
    GROUP = "policy.agent"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"normalize_states": Flag(), "policy_penalty": Num(low=0, closed=True),
              "penalty_form": OneOf(*PENALTY_FORMS), "grad_clip": Num(low=0, optional=True),
              "batched_critics": Flag()}


class TrainLogContract(Declared):
    """The rule of ``experiment.train_log_every`` (:class:`hx.sb3.logger.TrainLog`)."""

    GROUP = "experiment"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"train_log_every": Int(1)}
