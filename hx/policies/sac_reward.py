"""Reactive exploration: SB3 SAC in the real env, rewarded by the current model's intrinsic reward."""
from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch

from hx.core.buffer import TransitionBuffer
from hx.core.checkpoint import CheckpointHook
from hx.models.base import DynamicsModel
from hx.policies.base import ExplorationPolicy
from hx.policies.contracts import RewardSACContract
from hx.rewards.base import IntrinsicReward
from hx.sb3.checkpoint_callback import LearnCheckpoints
from hx.sb3.explore_sac import AgentTerms, set_state_normalization
from hx.sb3.logger import DumpWhenDue, TrainLog
from hx.sb3.reward_wrapper import IntrinsicRewardWrapper
from hx.sb3.sac_agent import SAC, SACSettings, learn, make_sac, save_agent
from hx.sb3.sac_state import load_agent_state


class RewardMeans(gym.Wrapper):
    """Keeps the sum and count of the rewards handed out, for their mean since the last :meth:`take_mean`."""

    def __init__(self, env: gym.Env, scale: float) -> None:
        super().__init__(env)
        self.scale, self.total, self.count = float(scale), 0.0, 0

    def step(self, action):
        out = self.env.step(action)
        self.total, self.count = self.total + float(out[1]), self.count + 1
        return out

    def take_mean(self) -> float | None:
        """The mean unscaled reward of the steps since the last call (None when there were none)."""
        mean = self.total / self.scale / self.count if self.count else None
        self.total, self.count = 0.0, 0
        return mean


class RewardSAC(RewardSACContract, ExplorationPolicy):
    """The ``sac_reward`` policy: SB3's own ``learn`` loop drives the real env.

    The env it is given already reports every transition to the experiment (which stores it and
    refits the model every k steps); this policy only wraps the reward and lets SB3 train, with
    ``warmup_steps`` uniformly random actions first (SB3's ``learning_starts``).

    Args:
        model: the dynamics model (None for ``rnd``, whose reward carries its own networks).
        reward: the intrinsic reward.
        sac: SAC hyper-parameters (:class:`SACSettings` or a mapping of its fields).
        train_freq, gradient_steps: SB3's update schedule (one update per env step by default).
        agent: what MAX's agent adds to SB3's SAC (:class:`AgentTerms` or a mapping of its fields);
            the state normalization is the model's, updated after every refit, so it needs a model
            (``method=rnd`` has none and turns it off). None: MAX's (the defaults).
        seed: seeds the env's action space (warm-up actions) and first reset.
        device: torch device of the agent.
        train_log: where SAC's training diagnostics go (``sac/explore/*``, step = env steps); None: nowhere.
    """

    def __init__(self, *, model: DynamicsModel | None, reward: IntrinsicReward,
                 sac: SACSettings | Mapping | None = None, train_freq: int = 1, gradient_steps: int = 1,
                 agent: AgentTerms | Mapping | None = None, seed: int = 0, device: torch.device | str = "cpu",
                 train_log: TrainLog | None = None) -> None:
        if reward is None:
            raise ValueError("sac_reward needs an intrinsic reward (reward=variance|jrd|icm|rnd)")
        self.check_params(dict(train_freq=train_freq, gradient_steps=gradient_steps, seed=seed))
        self.model, self.reward = model, reward
        self.settings = SACSettings.create(sac)
        self.terms = AgentTerms.create(agent)
        if self.terms.normalize_states and model is None:
            raise ValueError(
                "policy.agent.normalize_states=true needs a dynamics model (its normalizer); model=none has none"
            )
        self.train_freq, self.gradient_steps = int(train_freq), int(gradient_steps)
        self.seed, self.device = int(seed), torch.device(device)
        self.agent: SAC | None = None
        self.log = None if train_log is None else train_log.writer("sac/explore")
        self.rewards: RewardMeans | None = None

    def run(self, env: gym.Env, steps: int, warmup_steps: int, *, checkpoint: CheckpointHook | None = None,
            snapshot: Callable[[], dict] | None = None, resumed: dict | None = None,
            restore: Callable[[], None] | None = None) -> None:
        """Explore for ``steps`` real steps (the first ``warmup_steps`` random).

        With ``checkpoint``, SB3's loop is checkpointed after episode ends (``snapshot()``: the
        caller's part); with ``resumed`` (such a checkpoint) the agent continues from it, once
        ``restore()`` has put back the caller's part and the generators."""
        means = self.rewards = RewardMeans(IntrinsicRewardWrapper(env, self.reward, self.model,
                                                                  self.settings.reward_scale),
                                           self.settings.reward_scale)
        wrapped: gym.Env = means
        if resumed is None:
            wrapped.action_space.seed(self.seed)
        callback = None
        if checkpoint is not None:
            callback = LearnCheckpoints(checkpoint, snapshot)
            wrapped = callback.wrap(wrapped)
        agent = self.agent = make_sac(
            wrapped,
            self.settings,
            device=self.device,
            learning_starts=warmup_steps,
            train_freq=self.train_freq,
            gradient_steps=self.gradient_steps,
            log=self.log,
            **self.terms.sac_kwargs(),
        )
        if resumed is not None:
            load_agent_state(agent, resumed["agent"])
            if restore is not None:
                restore()
        else:
            vec_env = agent.get_env()
            assert vec_env is not None  # make_sac built the agent on the env
            vec_env.seed(self.seed)
        done = agent.num_timesteps
        callbacks: list[LearnCheckpoints | DumpWhenDue] = [] if callback is None else [callback]
        if self.log is not None:  # dumps SB3's losses every experiment.train_log_every env steps
            callbacks.append(DumpWhenDue(self.log))
        learn(agent, steps - done, callbacks, reset=resumed is None)

    def update(self, buffer: TransitionBuffer, state: np.ndarray) -> dict[str, float] | None:
        """No retraining here (SB3 trains as it steps): after each refit the agent's state
        normalization takes the model's new statistics; returns the mean intrinsic reward of the
        real steps since the last refit (``intrinsic_reward``, unscaled)."""
        if self.terms.normalize_states and self.agent is not None:
            if self.model is None:
                raise ValueError("agent.normalize_states reads a dynamics model's state statistics: pick a model")
            set_state_normalization(self.agent, *self.model.state_statistics())
        mean = None if self.rewards is None else self.rewards.take_mean()
        return None if mean is None else {"intrinsic_reward": mean}

    def act(self, obs: np.ndarray) -> np.ndarray:
        if self.agent is None:
            raise RuntimeError("RewardSAC.act: the agent exists once run() has started")
        action, _ = self.agent.predict(obs, deterministic=False)
        return action

    def save(self, path: Path) -> Path | None:
        """Save the agent as an SB3 zip (loadable with ``stable_baselines3.SAC.load``); None if untrained."""
        return save_agent(self.agent, path)
