"""The contracts of the exploration policies: what each policy class declares for start-up validation
(the env families it handles, the model and reward it needs, its parameters' rules and its checks of
the pairing), without torch or Stable-Baselines3.

Each policy class of conf/policy/ inherits its contract from here (``MCTSPolicy(MCTSPolicyContract,
TablePlanner)``), and validation reads the contract alone (hx.core.contracts): a refused policy or
pairing prints before torch is imported. The bases mirror the policies' own (hx.policies.base,
hx.policies.finite, hx.policies.model_table): :class:`ExplorationContract` for the continuous envs'
policies, :class:`FiniteContract` for the finite envs', :class:`TablePlannerContract` for planners in
the models' table.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

from hx.core.params import Declared, Flag, Int, Num, OneOf, Rule, refuse
from hx.rewards.contracts import RewardContract, RewardNormContract
from hx.sb3.sac_settings import FOLLOW, NEXT_STATES, SAC_FAMILIES, SAC_POLICY_REASON, AgentTermsContract, SACSettings

#: MCTS's backups and leaf evaluations (hx.policies.mcts)
BACKUPS = ("mean", "max")
LEAVES = ("rollouts", "values")
#: ImaginationSAC's choices (hx.policies.sac_imagination)
IMAGINATION_STARTS = ("current", "buffer")
RESAMPLE = ("step", "retrain")
REAL_TRANSITIONS = ("all", "whole_rows")
#: where DifferentiableDisagreement's states come from (hx.policies.disagreement_diff)
DISAGREEMENT_STARTS = ("buffer", "current")


class PolicyContract(Declared):
    """What every exploration policy declares (class attributes) for start-up validation.

    Attributes:
        families: the env families it handles: ``"discrete"`` (finite states, discrete actions:
            the chain) and/or ``"continuous"`` (Box actions). Each base states its own
            (:class:`ExplorationContract` continuous, :class:`FiniteContract` discrete) and a policy
            built on SB3's SAC says so (``hx.sb3.sac_settings.SAC_FAMILIES``); this class states none,
            so a policy that states no family is refused on every env.
        family_reason: why it handles only those, said when an env of another family is picked.
        needs_model: it plans or trains in a learned dynamics model.
        needs_reward: it maximizes an intrinsic reward.
        needs_reason: what it does with them, said when one is missing.
        imagined_only: it scores only transitions it imagines in the models, which have no
            observed next observation: a reward that needs one (``needs_next_obs``) cannot work.
        transferable: its final policy is an SB3 SAC whose actor experiment=transfer can start the
            task agent from (random actions have none).
    """

    GROUP = "policy"
    families: ClassVar[tuple[str, ...]] = ()
    family_reason: ClassVar[str] = "states no env family it handles (Policy.families)"
    needs_model: ClassVar[bool] = False
    needs_reward: ClassVar[bool] = False
    needs_reason: ClassVar[str] = ""
    imagined_only: ClassVar[bool] = False
    transferable: ClassVar[bool] = False

    @classmethod
    def check_choices(cls, name: str, *, family: str, env: str, model: str | None, reward: str | None,
                      reward_cls: type[RewardContract] | None, params: Mapping[str, Any] | None = None) -> None:
        """Raise :class:`hx.core.params.ConfigError` when the env, model or reward picked cannot work
        with this policy (``name`` is its config option; model / reward None when not set;
        ``params`` its resolved parameters)."""
        if family not in cls.families:
            refuse("policy", name, f"policy={name} {cls.family_reason}, but env={env} is a {family} env")
        if cls.needs_model and model is None:
            refuse("policy", name, f"policy={name} {cls.needs_reason}, but model=none")
        if cls.needs_reward and reward is None:
            refuse("policy", name, f"policy={name} {cls.needs_reason}, but reward=none")
        if cls.imagined_only and getattr(reward_cls, "needs_next_obs", False):
            refuse("reward", reward, f"reward={reward} needs the observed next observation, and policy={name} "
                                     "scores only imagined transitions, which lack one; use a reward of the "
                                     "predictions alone (variance, jsd, jrd)")


class ExplorationContract(PolicyContract):
    """What the exploration policies of continuous envs declare (:class:`hx.policies.base.ExplorationPolicy`).

    Attributes:
        retrain_each_episode: the loop calls ``update`` again at every real episode start
            (after the first refit), from the reset state: MAX discards its agent at every episode
            end and trains a fresh one from where the agent then is.
        drives_env: the policy runs its own loop over the real env (``run``, SB3's ``learn``)
            instead of answering ``act`` in hx's loop.
    """

    families: ClassVar[tuple[str, ...]] = ("continuous",)
    family_reason: ClassVar[str] = "acts with continuous (Box) actions"
    retrain_each_episode: bool = False  # an instance may set it (policy.retrain_each_episode)
    drives_env: ClassVar[bool] = False
    transferable = True


class FiniteContract(PolicyContract):
    """What the exploration policies of finite envs declare (:class:`hx.policies.finite.FinitePolicy`)."""

    families: ClassVar[tuple[str, ...]] = ("discrete",)
    family_reason = "plans over a finite state set with discrete actions"


class TablePlannerContract(FiniteContract):
    """A planner in the models' table (:class:`hx.policies.model_table.TablePlanner`)."""

    needs_model = needs_reward = True
    needs_reason = "plans in learned models, scoring them by an intrinsic reward; pick a model, or method=random"


class MCTSContract(Declared):
    """The search's parameters (:class:`hx.policies.mcts.MCTS`, whose docstring says what each does)."""

    GROUP = "policy"
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "iterations": Int(1), "rollouts": Int(1), "depth": Int(0, optional=True), "c": Num(low=0, closed=True),
        "backup": OneOf(*BACKUPS), "normalize_q": Flag(), "gamma": Num(low=0, high=1), "leaf": OneOf(*LEAVES)}


class MCTSPolicyContract(TablePlannerContract):
    """``policy=mcts`` (:class:`hx.policies.mcts.MCTSPolicy`): the search's parameters and its seed."""

    IMPLEMENTATION: ClassVar[str] = "hx.policies.mcts.MCTSPolicy"
    imagined_only = True  # the tree's transitions are the models' predictions (hx.policies.model_table)
    PARAMS: ClassVar[Mapping[str, Rule]] = {**MCTSContract.PARAMS, "seed": Int(0)}


class RandomPolicyContract(ExplorationContract, FiniteContract):
    """``policy=random`` (:class:`hx.policies.random.RandomPolicy`): both families, nothing to transfer."""

    IMPLEMENTATION: ClassVar[str] = "hx.policies.random.RandomPolicy"
    families = ("discrete", "continuous")
    transferable = False
    PARAMS: ClassVar[Mapping[str, Rule]] = {"seed": Int(0)}


class ImaginationSACContract(ExplorationContract):
    """``policy=sac_imagination`` (:class:`hx.policies.sac_imagination.ImaginationSAC`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.policies.sac_imagination.ImaginationSAC"
    families, family_reason = SAC_FAMILIES, SAC_POLICY_REASON
    needs_model = needs_reward = True
    needs_reason = ("trains SAC in a learned model on an intrinsic reward; use policy=sac_reward for a "
                    "reward without a model (rnd)")
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "n_actors": Int(1), "horizon": Int(1), "episodes": Int(1), "random_episodes": Int(0),
        "updates_per_episode": Int(1), "real_updates": Int(0), "fresh_agent": Flag(),
        "start": OneOf(*IMAGINATION_STARTS), "reset_replay": Flag(), "deterministic": Flag(),
        "resample": OneOf(*RESAMPLE), "retrain_each_episode": Flag(), "next_state": OneOf(*NEXT_STATES),
        "follow": OneOf(*FOLLOW), "real_transitions": OneOf(*REAL_TRANSITIONS), "seed": Int(0)}
    NESTED: ClassVar[Mapping[str, type[Declared]]] = {"agent": AgentTermsContract, "sac": SACSettings,
                                                     "reward_norm": RewardNormContract}


class RewardSACContract(ExplorationContract):
    """``policy=sac_reward`` (:class:`hx.policies.sac_reward.RewardSAC`): SB3's SAC on the real env."""

    IMPLEMENTATION: ClassVar[str] = "hx.policies.sac_reward.RewardSAC"
    families, family_reason = SAC_FAMILIES, SAC_POLICY_REASON
    drives_env = True
    needs_reward = True
    needs_reason = "replaces the env's reward by an intrinsic reward; pick one (reward=variance|jrd|icm|rnd)"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"train_freq": Int(1), "gradient_steps": Int(1), "seed": Int(0)}
    NESTED: ClassVar[Mapping[str, type[Declared]]] = {"agent": AgentTermsContract, "sac": SACSettings}

    @classmethod
    def check_choices(cls, name: str, *, params: Mapping | None = None, **picked) -> None:
        super().check_choices(name, params=params, **picked)
        agent = (params or {}).get("agent") or {}
        if picked.get("model") is None and agent.get("normalize_states"):
            refuse("policy.agent.normalize_states", True, f"policy={name} normalizes the agent's states with the "
                   "dynamics model's normalizer, and model=none has none (set policy.agent.normalize_states=false)")


class DifferentiableDisagreementContract(ExplorationContract):
    """``policy=disagreement_diff`` (:class:`hx.policies.disagreement_diff.DifferentiableDisagreement`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.policies.disagreement_diff.DifferentiableDisagreement"
    families, family_reason = SAC_FAMILIES, SAC_POLICY_REASON
    needs_model = needs_reward = True
    needs_reason = "differentiates an intrinsic reward through a learned model"
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "updates": Int(1), "batch_size": Int(1), "horizon": Int(1), "entropy_coef": Num(low=0, closed=True),
        "normalize_states": Flag(), "start": OneOf(*DISAGREEMENT_STARTS), "deterministic": Flag(), "seed": Int(0)}
    NESTED: ClassVar[Mapping[str, type[Declared]]] = {"sac": SACSettings, "reward_norm": RewardNormContract}

    @classmethod
    def check_choices(cls, name: str, *, reward_cls: type[RewardContract] | None, **picked) -> None:
        super().check_choices(name, reward_cls=reward_cls, **picked)
        if reward_cls is not None and reward_cls.needs_next_obs:
            refuse("reward", picked["reward"], f"policy={name} ascends a reward of the predictions at (s, pi(s)); "
                                               "this one needs the observed next state (use reward=variance or jrd)")

