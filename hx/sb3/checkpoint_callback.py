"""Checkpoints inside SB3's ``learn`` loop, at the first rollout start after an episode ended.

SB3 resets a finished episode's env inside ``VecEnv.step``, stores the transition after the step's
callbacks, then trains. Each piece of state is therefore taken where it is whole:

- at the step that ends an episode, before SB3's reset (:class:`EpisodeEnds`, innermost wrapper):
  the env's generators and whatever else the caller snapshots (the exploration recorder);
- at the next rollout start (:class:`LearnCheckpoints`): the agent with that last transition
  stored and trained on, and the process-wide generators.

A resumed agent continues with ``learn(remaining, reset_num_timesteps=False)``: SB3 then resets the
env once, which with the restored generators is the reset the stopped run made.
"""
from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback

from hx.core.checkpoint import CheckpointHook
from hx.core.rng_state import env_rng_state
from hx.sb3.sac_state import agent_state


class EpisodeEnds(gym.Wrapper):
    """Calls ``on_end()`` after every step that ends an episode, before anyone resets the env."""

    def __init__(self, env: gym.Env, on_end: Callable[[], None]) -> None:
        super().__init__(env)
        self.on_end = on_end

    def step(self, action):
        out = self.env.step(action)
        if out[2] or out[3]:
            self.on_end()
        return out


class LearnCheckpoints(BaseCallback):
    """Hands ``{**snapshot(), "env": <generators>, "agent": <agent state>}`` to the checkpoint hook.

    Give SB3 the env through :meth:`wrap`, which adds the episode-end hook.

    Args:
        checkpoint: called at each such boundary with the run's env step and the state; it saves
            when due (:data:`hx.core.checkpoint.CheckpointHook`).
        snapshot: the caller's state at an episode end (e.g. the exploration recorder's), or None.
        step: env steps of the whole run at the moment (default: the agent's ``num_timesteps``).
    """

    def __init__(self, checkpoint: CheckpointHook, snapshot: Callable[[], dict] | None = None,
                 step: Callable[[int], int] | None = None) -> None:
        super().__init__()
        self.checkpoint, self.snapshot = checkpoint, snapshot
        self.to_run_step = step or (lambda n: n)
        self._env: gym.Env | None = None
        self._pending: tuple[int, dict] | None = None

    def wrap(self, env: gym.Env) -> gym.Env:
        """``env`` with the episode-end hook (give the result to SB3)."""
        self._env = env
        return EpisodeEnds(env, self._episode_ended)

    def _episode_ended(self) -> None:
        if getattr(self, "model", None) is None:  # stepped outside learn (a warm-up roll): no checkpoint point
            return
        state = {"env": env_rng_state(self._env), **(self.snapshot() if self.snapshot else {})}
        self._pending = (self.model.num_timesteps + self.model.n_envs, state)  # SB3 counts it after the step

    def _on_rollout_start(self) -> None:
        pending, self._pending = self._pending, None
        if pending is None or pending[0] != self.model.num_timesteps:
            return  # no episode ended right before this rollout
        steps, state = pending
        agent = self.model
        assert isinstance(agent, SAC)  # the hook checkpoints SAC agents (sac_state)
        self.checkpoint(self.to_run_step(steps), lambda: {**state, "agent": agent_state(agent)})

    def _on_step(self) -> bool:
        return True
