"""The contract of an exploration policy of finite envs (``env.family: discrete``): how the
discrete explore loop (hx.experiments.explore_discrete) builds it and what it calls.

The loop builds the policy a config names with those of these keyword arguments its constructor
takes (all of them where it takes ``**kwargs``):

- ``model``: the dynamics model, or None (``model=none``);
- ``reward``: the intrinsic reward, or None;
- ``observations``: (S, do) float32 tensor, every observation of the env, row s is state s
  (:meth:`hx.envs.finite.FiniteEnv.observations`), on the run's device;
- ``action_space``: the env's ``Discrete(A)``.

and then calls ``act(state, steps_left)`` at every real step. Planners in the models' table
(hx.policies.model_table.TablePlanner: MCTS) and the random baseline implement it.
"""
from __future__ import annotations

from hx.policies.base import Policy
from hx.policies.contracts import FiniteContract


class FinitePolicy(FiniteContract, Policy):
    """Base of the exploration policies of finite envs, and what their loop may call (what they declare:
    :class:`hx.policies.contracts.FiniteContract`)."""

    def act(self, state: int, steps_left: int) -> int:
        """The action to take in the real env.

        Args:
            state: the current state index.
            steps_left: real steps left in the episode, this one included (>= 1).
        """
        raise NotImplementedError

    def get_state(self) -> dict:
        """Everything a checkpoint needs to continue exactly."""
        return {}

    def set_state(self, state: dict) -> None:
        """Restore :meth:`get_state`'s output."""
