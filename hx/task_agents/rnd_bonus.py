"""The task reward plus an RND exploration bonus, for the SAC task agent itself [supp A.3]:

``r' = r + bonus_scale * rnd(s')``, with RND's predictor refit on the visited next states as its
schedule says (every step by default). ``task_agent=rnd_bonus`` (method=rnd_bonus) trains SB3 SAC on it from scratch (no
exploration stage), which is how the supplement runs RND on HalfCheetah with external reward.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.logger import Logger

from hx.core.buffer import TransitionBuffer
from hx.core.nonfinite import check_loss
from hx.core.utils import flat_dim
from hx.rewards.rnd import RND
from hx.task_agents.base import TaskAgent
from hx.task_agents.contracts import RNDBonusAgentContract


class RNDBonus(gym.Wrapper):
    """Adds ``bonus_scale`` times RND's novelty of the next observation to the env's reward.

    Args:
        env: the task env.
        rnd: the RND reward (fit on the visited next states; ``fit_every`` steps between fits).
        bonus_scale: weight of the bonus against the task reward (>= 0).

    ``info["rnd_bonus"]`` carries the unweighted bonus of each step. Given the task agent's SB3
    ``logger``, the wrapper also records ``rnd_bonus/bonus`` (the mean unweighted bonus between
    the logger's dumps) and ``rnd_bonus/rnd_loss`` (RND's last fit loss) into it.
    """

    def __init__(self, env: gym.Env, rnd: RND, bonus_scale: float = 1.0) -> None:
        super().__init__(env)
        RNDBonusAgent.check_params({"bonus_scale": bonus_scale})
        self.rnd, self.bonus_scale = rnd, float(bonus_scale)
        dim = flat_dim(env.observation_space)
        self.visited = TransitionBuffer(dim, 0, device=rnd.device)  # next states only (act: 0 wide)
        self.steps = 0
        self.logger: Logger | None = None  # the task agent's, set once the agent exists

    def step(self, action):
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        self.visited.add(next_obs, np.zeros(0, np.float32), next_obs)
        self.steps += 1
        if self.steps % self.rnd.fit_every == 0:
            obs, act, seen = self.visited.tensors()
            loss = check_loss(self.rnd.fit(obs, act, seen)["loss"], "RND", self.steps)
            if self.logger is not None:
                self.logger.record("rnd_bonus/rnd_loss", loss)
        bonus = float(self.rnd(next_obs=torch.as_tensor(next_obs, dtype=torch.float32)[None])[0])
        if self.logger is not None:
            self.logger.record_mean("rnd_bonus/bonus", bonus)
        info = {**info, "rnd_bonus": bonus}
        return next_obs, float(reward) + self.bonus_scale * bonus, terminated, truncated, info

    def get_state(self) -> dict:
        """RND's networks and the visited states (checkpoints)."""
        return {"rnd": self.rnd.get_state(), "visited": self.visited.get_state(), "steps": self.steps}

    def set_state(self, state: dict) -> None:
        self.rnd.set_state(state["rnd"])
        self.visited.set_state(state["visited"])
        self.steps = int(state["steps"])


class RNDBonusAgent(RNDBonusAgentContract, TaskAgent):
    """The task agent trained on the task reward plus RND's bonus (:class:`RNDBonus`)."""

    def __init__(self, bonus_scale: float = 1.0) -> None:
        self.check_params({"bonus_scale": bonus_scale})
        self.bonus_scale = float(bonus_scale)
        self.bonus: RNDBonus | None = None

    def wrap_env(self, env: gym.Env, reward: RND | None = None) -> gym.Env:
        """The env with RND's bonus added; ``reward`` is the RND that start-up validation checked."""
        if reward is None:
            raise ValueError("the RND bonus needs reward=rnd (hx.rewards.rnd.RND)")
        self.bonus = RNDBonus(env, reward, self.bonus_scale)
        return self.bonus

    def _wrapped(self) -> RNDBonus:
        if self.bonus is None:
            raise RuntimeError("wrap_env has not been called")
        return self.bonus

    def attach(self, agent) -> None:
        self._wrapped().logger = agent.logger  # rnd_bonus/bonus and rnd_bonus/rnd_loss into SAC's dumps

    def get_state(self) -> dict | None:
        return self._wrapped().get_state()

    def set_state(self, state: dict | None) -> None:
        if state is None:
            raise ValueError("a checkpoint of the RND bonus agent holds the bonus's state")
        self._wrapped().set_state(state)
