"""The contract of a task agent: what the transfer asks of it, declared by the class."""
from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym

from hx.sb3.eager_sac import EagerSAC
from hx.sb3.sac_agent import SAC
from hx.task_agents.contracts import PlainSACContract, TaskAgentContract


class TaskAgent(TaskAgentContract):
    """How the transfer's SB3 SAC is built, what it trains on, and what it keeps in a checkpoint.
    What it declares for start-up validation (``PARAMS``, ``needs_reward``, ``check_choices``) is its
    contract (:class:`hx.task_agents.contracts.TaskAgentContract`); each task agent inherits its own.

    Class attributes:
        sac_class: the SB3 SAC (sub)class the task agent is.
    """

    sac_class: ClassVar[type[SAC]] = EagerSAC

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


class PlainSAC(PlainSACContract, TaskAgent):
    """SB3 SAC on the task reward, nothing else: the supplement's task agent."""
