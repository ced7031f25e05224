"""The bookkeeping of exploration, fed by every real transition.

:class:`Refits`, the schedule both explore loops refit through: what learns from the buffer (the
model, a reward with networks of its own) is refit on all of it every k env steps after the
warm-up, and a non-finite loss stops the run.

:class:`Recorder`, the continuous loop's: store the transition, update the coverage metric, refit
and retrain the policy after a refit of the model, from the real state it acts from next (when the
refit's step ended an episode: from the reset state, as MAX does), log coverage every ``log_every``
steps and the task return of every episode, all with step = environment steps. The discrete loop
(hx.experiments.explore_discrete) logs once per episode and uses :class:`Refits` alone.
"""
from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from hx.core.buffer import TransitionBuffer
from hx.core.nonfinite import check_loss
from hx.envs.coverage import BinCoverage
from hx.store.tracking import Run


def learners_of(model: Any, reward: Any) -> dict[str, Any]:
    """What is refit from the buffer, by label: the model (if any) first, then a reward that
    learns (``reward.learns``), under its ``label``."""
    learners = {"model": model} if model is not None else {}
    if reward is not None and reward.learns:
        learners[reward.label] = reward
    return learners


class Refits:
    """Refit every learner on the whole buffer every ``learner.fit_every`` env steps, counted from
    ``warmup_steps`` (refits at warmup, warmup + k, ...); the last loss of each is kept in ``losses``
    as ``<label>_loss``.

    Args:
        buffer: the exploration buffer.
        learners: by label, each with ``fit(obs, act, next_obs) -> dict`` (a ``"loss"``),
            ``fit_every``, ``get_state`` / ``set_state``; the first is the one the policy follows.
        warmup_steps: env steps before the first refit.

    A loss that is NaN or inf stops the run with :class:`hx.core.nonfinite.Diverged` naming the step.
    """

    def __init__(self, buffer: TransitionBuffer, learners: Mapping, warmup_steps: int = 0) -> None:
        self.buffer, self.learners, self.warmup_steps = buffer, dict(learners), int(warmup_steps)
        self.refits = 0  # refits of the first learner so far
        self.losses: dict[str, float] = {}

    def after_step(self, step: int, on_first: Callable[[], None] | None = None) -> None:
        """Refit what is due after env step ``step``; ``on_first()`` right after the first learner's
        refit (before the next learner's)."""
        if step < self.warmup_steps:
            return
        since = step - self.warmup_steps
        for i, (label, learner) in enumerate(self.learners.items()):
            if since % learner.fit_every:
                continue
            info = learner.fit(*self.buffer.tensors())
            self.losses[f"{label}_loss"] = check_loss(float(info["loss"]), type(learner).__name__, step)
            if i == 0:
                self.refits += 1
                if on_first is not None:
                    on_first()

    def get_state(self) -> dict:
        """The counter, the last losses and every learner."""
        return {"refits": self.refits, "losses": dict(self.losses),
                "learners": {label: learner.get_state() for label, learner in self.learners.items()}}

    def set_state(self, state: dict) -> None:
        self.refits, self.losses = int(state["refits"]), dict(state["losses"])
        for label, learner in self.learners.items():
            learner.set_state(state["learners"][label])


@dataclass
class Curves:
    """What the run logged, kept for the figures and the summary."""

    steps: list[int] = field(default_factory=list)
    values: list[dict[str, float]] = field(default_factory=list)
    episode_returns: list[float] = field(default_factory=list)


class Recorder:
    """Implements :class:`hx.envs.wrappers.TransitionSink` for the explore experiment.

    Args:
        buffer: the exploration buffer.
        metric: the env's coverage metric.
        learners: what is refit from the buffer, by label (``{"model": ..., "rnd": ...}``), each
            with ``fit(obs, act, next_obs) -> dict`` and ``fit_every``; logged as ``<label>_loss``.
        on_refit: ``on_refit(buffer, state)`` after the first learner's refit (the policy's
            retraining), with ``state`` the real observation the policy acts from next; returns
            stats to log, or None.
        retrain_each_episode: also call ``on_refit`` at every episode start once the first refit
            is done (MAX trains a fresh agent from every episode's start).
        warmup_steps: random steps before the first refit (refits at warmup, warmup + k, ...).
        log_every: env steps between metric logs (and at the last step).
        total_steps: the run's length, for the progress bar and the last log.
        mlflow_run: the MLflow run.

    A learner's loss that is NaN or inf stops the run with :class:`hx.core.nonfinite.Diverged` naming the step.
    """

    def __init__(self, buffer: TransitionBuffer, metric: BinCoverage, learners: Mapping, *,
                 on_refit: Callable[[TransitionBuffer, np.ndarray], dict | None] | None, warmup_steps: int,
                 log_every: int, total_steps: int, mlflow_run: Run, retrain_each_episode: bool = False) -> None:
        self.buffer, self.metric = buffer, metric
        self.refitting = Refits(buffer, learners, warmup_steps)
        self.on_refit = on_refit
        self.retrain_each_episode = bool(retrain_each_episode)
        self.pending = False  # a retraining waits for the next reset's state
        self.log_every, self.total_steps = log_every, total_steps
        self.mlflow_run = mlflow_run
        self.step = 0
        self.episode_return = 0.0
        self.curves = Curves()
        self.stats: dict[str, float] = {}  # the policy's last retraining stats
        self.bar = tqdm(total=total_steps, unit="step", desc="explore", dynamic_ncols=True, mininterval=1.0)

    # ---- TransitionSink ---------------------------------------------------------------------
    def on_reset(self, obs: np.ndarray) -> None:
        self.metric.update(obs)
        self.episode_return = 0.0
        if self.step >= self.total_steps:  # the reset after the run's last step: nothing acts again
            return
        if self.pending or (self.retrain_each_episode and self.refitting.refits > 0):
            self.pending = False
            self._retrain(obs)

    def on_step(self, obs, action, next_obs, reward: float, episode_over: bool) -> None:
        self.buffer.add(obs, action, next_obs)
        self.metric.update(next_obs)
        self.step += 1
        self.episode_return += reward
        if episode_over:
            self.curves.episode_returns.append(self.episode_return)
            self.mlflow_run.log_metrics({"task_return": self.episode_return}, step=self.step)
        self.refitting.after_step(self.step, lambda: self._after_model_refit(next_obs, episode_over))
        if self.step % self.log_every == 0 or self.step == self.total_steps:
            self._log()
        self.bar.update(1)

    # ---- the schedule -----------------------------------------------------------------------
    def _after_model_refit(self, state: np.ndarray, episode_over: bool) -> None:
        if episode_over:  # the policy acts next from the reset state: retrain there
            self.pending = True
        else:
            self._retrain(state)

    def _retrain(self, state: np.ndarray) -> None:
        if self.on_refit is not None:
            self.stats.update(self.on_refit(self.buffer, np.asarray(state)) or {})

    def _log(self) -> None:
        values = self.metric.values()
        self.curves.steps.append(self.step)
        self.curves.values.append(values)
        self.mlflow_run.log_metrics({**values, **self.refitting.losses, **self.stats}, step=self.step)
        self.bar.set_postfix(coverage=f"{values['coverage']:.3f}")

    # ---- checkpoints ------------------------------------------------------------------------
    def get_state(self) -> dict:
        """Counters, curves, last stats, the buffer, the metric and the refits (every learner)."""
        curves = self.curves
        return {"step": self.step, "episode_return": self.episode_return, "pending": self.pending,
                "curves": {"steps": curves.steps, "values": curves.values, "episode_returns": curves.episode_returns},
                "stats": dict(self.stats), "refitting": self.refitting.get_state(),
                "buffer": self.buffer.get_state(), "metric": self.metric.get_state()}

    def set_state(self, state: dict) -> None:
        self.step, self.episode_return = int(state["step"]), float(state["episode_return"])
        self.refitting.set_state(state["refitting"])
        self.stats = dict(state["stats"])
        self.pending = bool(state.get("pending", False))
        self.curves = Curves(**state["curves"])
        self.buffer.set_state(state["buffer"])
        self.metric.set_state(state["metric"])
        self.bar.reset(total=self.total_steps)
        self.bar.update(self.step)

    def close(self) -> None:
        self.bar.close()
