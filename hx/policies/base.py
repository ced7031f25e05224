"""The contract of an exploration policy: what it handles and needs, and what a loop may ask of it.

Start-up validation reads the class attributes of :class:`Policy` (through the class a config's
``_target_`` names) and calls its declared parameter checks; the explore loop of continuous envs
calls the methods of :class:`ExplorationPolicy`, never probes for them. A new policy subclasses
one of them, sets what differs and overrides what it has; ``act`` is the only method without a
default.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import gymnasium as gym
import numpy as np

from hx.core.buffer import TransitionBuffer
from hx.core.checkpoint import CheckpointHook
from hx.core.params import Declared, refuse

if TYPE_CHECKING:
    from hx.rewards.base import IntrinsicReward


class Policy(Declared):
    """What every exploration policy declares (class attributes) for start-up validation.

    Attributes:
        families: the env families it handles: ``"discrete"`` (finite states, discrete actions:
            the chain) and/or ``"continuous"`` (Box actions). Each base states its own
            (:class:`ExplorationPolicy` continuous, :class:`hx.policies.finite.FinitePolicy`
            discrete) and a policy built on SB3's SAC says so (``hx.sb3.sac_agent.SAC_FAMILIES``);
            this class states none, so a policy that states no family is refused on every env.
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
                      reward_cls: type[IntrinsicReward] | None, params: Mapping[str, Any] | None = None) -> None:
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


class ExplorationPolicy(Policy):
    """Base of the exploration policies of continuous envs, and what their loop may call.

    Attributes:
        retrain_each_episode: the loop calls :meth:`update` again at every real episode start
            (after the first refit), from the reset state: MAX discards its agent at every episode
            end and trains a fresh one from where the agent then is.
        drives_env: the policy runs its own loop over the real env (:meth:`run`, SB3's ``learn``)
            instead of answering :meth:`act` in hx's loop.
    """

    families: ClassVar[tuple[str, ...]] = ("continuous",)
    family_reason: ClassVar[str] = "acts with continuous (Box) actions"
    retrain_each_episode: bool = False  # an instance may set it (policy.retrain_each_episode)
    drives_env: ClassVar[bool] = False
    transferable = True

    def run(self, env: gym.Env, steps: int, warmup_steps: int, *, checkpoint: CheckpointHook | None = None,
            snapshot: Callable[[], dict] | None = None, resumed: dict | None = None,
            restore: Callable[[], None] | None = None) -> None:
        """Drive ``env`` for ``steps`` real steps itself (only when ``drives_env``)."""
        raise NotImplementedError(f"{type(self).__name__} does not drive the env (drives_env is False)")

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The action to take in the real env at ``obs``."""
        raise NotImplementedError

    def update(self, buffer: TransitionBuffer, state: np.ndarray) -> dict[str, float] | None:
        """Retrain after a refit of the model (or at an episode start, see above).

        Args:
            buffer: the exploration buffer (all real transitions so far).
            state: (d,) the real state the policy acts from next.

        Returns:
            Stats to log, or None.
        """
        return None

    def get_state(self) -> dict:
        """Everything a checkpoint needs to continue exactly."""
        return {}

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`'s output."""

    def save(self, path: Path) -> Path | None:
        """Save the final policy as a run artifact; the path written, or None if nothing to save."""
        return None
