"""Evaluation of an SB3 agent's deterministic policy: a function, and a callback that calls it inside ``learn``.

As SB3's ``EvalCallback`` (``stable_baselines3.common.callbacks``), :class:`EvalCallback` evaluates
every ``every`` steps and keeps the curve; it knows nothing of the experiment that uses it: that
one hands it the env, the schedule, the seeds, where the values go and what else to measure.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from hx.core.sinks import MetricSink


class EpisodeMetric(Protocol):
    """What an evaluation measures beside the return: it sees every observation of the episodes
    (``update``) and then says its values (``extra_values``); e.g. an env's exploration metric."""

    def update(self, obs: np.ndarray) -> None: ...

    def extra_values(self) -> dict[str, float]: ...


def evaluate(agent: BaseAlgorithm, env: gym.Env, episodes: int, seed: int,
             observe: Callable[[np.ndarray], None] | None = None) -> list[float]:
    """Returns of ``episodes`` episodes of ``agent``'s deterministic policy, reset with seeds
    ``seed, seed + 1, ...`` (the same episodes at every evaluation). ``observe`` is given every
    observation the episodes pass through (e.g. an env metric's ``update``)."""
    returns = []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
        total, done = 0.0, False
        while not done:
            if observe is not None:
                observe(obs)
            action, _ = agent.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        if observe is not None:
            observe(obs)
        returns.append(total)
    return returns


class EvalCallback(BaseCallback):
    """Evaluates the agent every ``every`` steps of the caller's count and at its last step, logs, keeps the curve.

    Each evaluation logs the mean return as ``eval/return`` and, with ``metric`` (a fresh one per
    evaluation), its values over the evaluation episodes as ``eval/<name>``, at the caller's step.

    Args:
        env: the env evaluated in (a copy of the task env: evaluation steps are not training steps).
        every: steps between evaluations.
        episodes: episodes per evaluation.
        seed: the first episode's reset seed (then ``seed + 1``, ...).
        sink: where the values go (the job's run).
        offset: the caller's steps before the agent's step 0 (the caller's step is ``offset +
            num_timesteps``).
        total: the caller's last step, evaluated whatever ``every`` says.
        metric: makes the measure of an evaluation beside its return; None: the return alone.
        on_result: called with each evaluation's mean return (e.g. a progress bar's postfix).

    Attributes:
        steps, returns: the evaluations so far (the caller's step, the mean return).
    """

    def __init__(self, env: gym.Env, *, every: int, episodes: int, seed: int, sink: MetricSink, offset: int = 0,
                 total: int | None = None, metric: Callable[[], EpisodeMetric] | None = None,
                 on_result: Callable[[float], None] | None = None) -> None:
        super().__init__()
        self.env, self.every, self.episodes, self.seed, self.sink = env, every, episodes, seed, sink
        self.offset, self.total, self.metric, self.on_result = offset, total, metric, on_result
        self.steps: list[int] = []
        self.returns: list[float] = []

    def evaluate_now(self, step: int) -> None:
        """Evaluate the agent now and log the values at ``step`` (the caller's step)."""
        metric = self.metric() if self.metric is not None else None
        mean = float(np.mean(evaluate(self.model, self.env, self.episodes, self.seed,
                                      observe=metric.update if metric is not None else None)))
        self.steps.append(step)
        self.returns.append(mean)
        extra = metric.extra_values() if metric is not None else {}
        self.sink.log_metrics({"eval/return": mean, **{f"eval/{k}": float(v) for k, v in extra.items()}}, step=step)
        if self.on_result is not None:
            self.on_result(mean)

    def _on_step(self) -> bool:
        step = self.offset + self.num_timesteps
        if step % self.every == 0 or step == self.total:
            self.evaluate_now(step)
        return True
