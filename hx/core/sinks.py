"""Where logged metrics go, as the layers below the run see it: anything with ``log_metrics``.

The job's MLflow run (:class:`hx.store.tracking.Run`) is one, a test's recorder another; code that
writes metrics (SB3's output format, :mod:`hx.sb3.logger`) takes a :class:`MetricSink`
and imports nothing of the store.
"""
from __future__ import annotations

from typing import Protocol


class MetricSink(Protocol):
    """Takes metric values at an env step of the job.

    A sink may also have ``logged_steps`` ({metric: the last step it already holds}, a resumed
    run's); writers that find it continue after those steps.
    """

    def log_metrics(self, metrics: dict[str, float], step: int) -> None: ...
