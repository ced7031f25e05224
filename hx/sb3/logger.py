"""SB3's training diagnostics into the job's metric sink (its MLflow run), through SB3's own extension point.

SB3's ``Logger`` writes whatever is recorded (``train/actor_loss``, ``train/critic_loss``,
``train/ent_coef``, ``train/ent_coef_loss``, ``train/learning_rate``, ``train/n_updates``, and
what hx records itself: ``psne/noise_std``, ``rnd_bonus/bonus``, ...) to its output formats at
every ``dump``. :class:`MLflowOutputFormat` is such a format (a ``KVWriter``, as SB3's docs show
for MLflow): it renames ``train/<x>`` to ``<namespace>/<x>`` (``sac/explore``, ``sac/task``),
passes hx's own namespaces through unchanged, drops SB3's console ones (``time/``, ``rollout/``)
and writes at most once per ``every`` env steps, with step = env steps of the whole job.

Who dumps: inside SB3's ``learn`` the callback :class:`DumpWhenDue` (every env step it asks the
writer whether a value is due); hx's own loops call ``agent.logger.dump(step)`` themselves.
"""
from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import KVWriter, Logger

from hx.core.sinks import MetricSink
from hx.sb3.sac_settings import TrainLogContract

SB3_TRAIN = "train/"
HX_NAMESPACES = ("psne/", "rnd_bonus/")  # what hx records into SB3's logger itself, kept as named
DEFAULT_EVERY = 1000  # env steps between logged values (experiment.train_log_every)


class MLflowOutputFormat(KVWriter):
    """An SB3 output format that logs to a :class:`hx.core.sinks.MetricSink`, namespaced and throttled.

    Args:
        run: where the values go (the job's MLflow run).
        namespace: what ``train/`` becomes (``sac/explore`` for an exploration SAC, ``sac/task``
            for the transfer's task agent).
        every: write only when ``(offset + step) // every`` has moved on since the last write:
            at most one value per key per ``every`` env steps.
        offset: env steps of the job before this agent's step 0 (the task agent's: exploration
            and warm-up), added to the step SB3 dumps with.
    """

    def __init__(self, run: MetricSink, namespace: str, every: int = DEFAULT_EVERY, offset: int = 0) -> None:
        TrainLog.check_params({"train_log_every": every})  # the rule is declared once, by TrainLog
        self.run, self.namespace, self.every, self.offset = run, namespace.rstrip("/"), every, int(offset)
        self.last: int | None = self._last_logged()  # env step of the last write
        self.writes = 0

    def _last_logged(self) -> int | None:
        """The last step a resumed run holds for this writer's keys (None: none), so that a resumed job
        writes at the steps the uninterrupted one would have written at."""
        mine = (f"{self.namespace}/", *HX_NAMESPACES)
        steps = [s for k, s in getattr(self.run, "logged_steps", {}).items() if k.startswith(mine)]
        return max(steps) if steps else None

    def due(self, step: int) -> bool:
        """Whether a dump at the agent's ``step`` would be written (step counted as SB3 counts it)."""
        return self.last is None or (self.offset + int(step)) // self.every > self.last // self.every

    def metrics(self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]]) -> dict[str, float]:
        """The numeric values this format logs, under their MLflow names."""
        out: dict[str, float] = {}
        for key, value in key_values.items():
            excluded = key_excluded.get(key) or ()
            if "mlflow" in excluded or isinstance(value, bool) or not isinstance(value, (numbers.Real, np.number)):
                continue
            if key.startswith(SB3_TRAIN):
                out[f"{self.namespace}/{key[len(SB3_TRAIN):]}"] = float(value)
            elif key.startswith(HX_NAMESPACES):
                out[key] = float(value)
        return out

    def write(self, key_values: dict[str, Any], key_excluded: dict[str, tuple[str, ...]], step: int = 0) -> None:
        if not self.due(step):
            return
        metrics = self.metrics(key_values, key_excluded)
        if not metrics:  # nothing trained yet (SB3's learning_starts): the next dump may still write
            return
        env_step = self.offset + int(step)
        self.run.log_metrics(metrics, step=env_step)
        self.last = env_step
        self.writes += 1

    def close(self) -> None:
        pass


def sb3_logger(writer: MLflowOutputFormat | None) -> Logger:
    """An SB3 logger writing to ``writer`` only (none: recording into nothing)."""
    return Logger(folder=None, output_formats=[] if writer is None else [writer])


class DumpWhenDue(BaseCallback):
    """Dumps the agent's logger inside SB3's ``learn`` whenever ``writer`` has a value due, so that
    the throttle counts env steps whatever the episodes' length (give ``learn`` ``log_interval=None``)."""

    def __init__(self, writer: MLflowOutputFormat | None) -> None:
        super().__init__()
        self.writer = writer

    def _on_step(self) -> bool:
        if self.writer is not None and self.writer.due(self.model.num_timesteps):
            self.model.logger.dump(step=self.model.num_timesteps)
        return True


class TrainLog(TrainLogContract):
    """Where the training diagnostics of SB3 agents go: the job's run, every ``train_log_every`` env steps.

    Args:
        run: where the values go (the job's MLflow run); None logs nothing (unit tests, agents
            built outside a job).
        train_log_every: env steps between logged values of each key (``experiment.train_log_every``;
            its rule is the contract's, :class:`hx.sb3.sac_settings.TrainLogContract`).
    """

    def __init__(self, run: MetricSink | None, train_log_every: int = DEFAULT_EVERY) -> None:
        self.check_params({"train_log_every": train_log_every})
        self.run, self.every = run, int(train_log_every)

    def writer(self, namespace: str, offset: int = 0) -> MLflowOutputFormat | None:
        """A fresh writer for one role (keep it across the agents of that role: it holds the throttle)."""
        return None if self.run is None else MLflowOutputFormat(self.run, namespace, self.every, offset)

