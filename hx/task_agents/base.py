"""The contract of a task agent: what the transfer asks of it, declared by the class."""
from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym

from hx.core.params import Declared, Rule, refuse
from hx.sb3.eager_sac import EagerSAC
from hx.sb3.sac_agent import SAC, SAC_FAMILIES, SAC_NEEDS

if TYPE_CHECKING:
    from hx.rewards.base import IntrinsicReward


class TaskAgent(Declared):
    """How the transfer's SB3 SAC is built, what it trains on, and what it keeps in a checkpoint.

    Class attributes:
        sac_class: the SB3 SAC (sub)class the task agent is.
        needs_reward: the class of the intrinsic reward the agent uses (a subclass of it is
            fine), None for none; the transfer builds it from ``reward`` and hands it to :meth:`wrap_env`.
    """

    GROUP: ClassVar[str] = "task_agent"
    PARAMS: ClassVar[Mapping[str, Rule]] = {}
    sac_class: ClassVar[type[SAC]] = EagerSAC
    needs_reward: ClassVar[type | None] = None

    @classmethod
    def check_choices(cls, name: str, *, family: str, env: str, reward: str | None,
                      reward_cls: type[IntrinsicReward] | None = None) -> None:
        """Refuse an env or reward this task agent cannot use (called before any compute)."""
        if family not in SAC_FAMILIES:
            refuse("task_agent", name, f"task_agent={name} is an SB3 SAC and {SAC_NEEDS}; env={env} has "
                                       f"discrete actions")
        wanted = cls.needs_reward
        if wanted is not None and not (isinstance(reward_cls, type) and issubclass(reward_cls, wanted)):
            refuse("reward", reward, f"task_agent={name} adds the bonus of {wanted.__module__}.{wanted.__name__}, "
                                     f"and reward={reward} is not one (method={name} picks it)")

    def sac_kwargs(self) -> dict[str, Any]:
        """Arguments of :attr:`sac_class` beyond SAC's own."""
        return {}

    def wrap_env(self, env: gym.Env, reward=None) -> gym.Env:
        """The env as the agent trains on it (the default: as it is)."""
        return env

    def attach(self, agent: SAC) -> None:
        """Called once the agent exists (e.g. to share its SB3 logger)."""

    def get_state(self) -> dict | None:
        """What a checkpoint keeps beyond the SB3 agent (None: nothing)."""
        return None

    def set_state(self, state: dict | None) -> None:
        """Restore :meth:`get_state`'s dict."""


class PlainSAC(TaskAgent):
    """SB3 SAC on the task reward, nothing else: the supplement's task agent."""
