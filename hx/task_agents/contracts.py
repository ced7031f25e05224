"""The contracts of the task agents: what each task agent class declares for start-up validation (the
env family and the reward it needs, its parameters' rules), without torch or Stable-Baselines3.

Each task agent class of conf/task_agent/ inherits its contract from here (``PSNE(PSNEContract,
TaskAgent)``), and validation reads the contract alone (hx.core.contracts): a task agent refused on a
discrete env prints before torch is imported. Which SB3 SAC class an agent is (``sac_class``) is
no part of a contract: :class:`hx.task_agents.base.TaskAgent` declares it.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from hx.core.contracts import implementation_name
from hx.core.params import Declared, Int, Num, Rule, refuse
from hx.rewards.contracts import RewardContract, RNDContract
from hx.sb3.sac_settings import SAC_FAMILIES, SAC_NEEDS


class TaskAgentContract(Declared):
    """What every task agent declares.

    Attributes:
        needs_reward: the contract of the intrinsic reward the agent uses (a reward class that
            inherits it is fine), None for none; the transfer builds it from ``reward``.
    """

    GROUP: ClassVar[str] = "task_agent"
    PARAMS: ClassVar[Mapping[str, Rule]] = {}
    needs_reward: ClassVar[type[RewardContract] | None] = None

    @classmethod
    def check_choices(cls, name: str, *, family: str, env: str, reward: str | None,
                      reward_cls: type[RewardContract] | None = None) -> None:
        """Refuse an env or reward this task agent cannot use (called before any compute)."""
        if family not in SAC_FAMILIES:
            refuse("task_agent", name, f"task_agent={name} is an SB3 SAC and {SAC_NEEDS}; env={env} has "
                                       f"discrete actions")
        wanted = cls.needs_reward
        if wanted is not None and not (isinstance(reward_cls, type) and issubclass(reward_cls, wanted)):
            refuse("reward", reward, f"task_agent={name} adds the bonus of {implementation_name(wanted)}, "
                                     f"and reward={reward} is not one (method={name} picks it)")


class PlainSACContract(TaskAgentContract):
    """``task_agent=sac`` (:class:`hx.task_agents.base.PlainSAC`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.task_agents.base.PlainSAC"


class PSNEContract(TaskAgentContract):
    """``task_agent=psne`` (:class:`hx.task_agents.psne.PSNE`; :class:`hx.task_agents.psne.PSNESAC` says
    what each parameter does)."""

    IMPLEMENTATION: ClassVar[str] = "hx.task_agents.psne.PSNE"
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "initial_std": Num(low=0), "target_distance": Num(low=0), "adaptation": Num(low=1),
        "adapt_every": Int(1), "resample_every": Int(1), "distance_batch": Int(1)}


class RNDBonusAgentContract(TaskAgentContract):
    """``task_agent=rnd_bonus`` (:class:`hx.task_agents.rnd_bonus.RNDBonusAgent`): RND's bonus on the task reward."""

    IMPLEMENTATION: ClassVar[str] = "hx.task_agents.rnd_bonus.RNDBonusAgent"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"bonus_scale": Num(low=0, closed=True)}
    needs_reward = RNDContract
