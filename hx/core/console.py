"""hx's console and job-log lines go through Python logging (logger ``hx`` and its children).

Under hx-run, Hydra configures the handlers from conf/hydra/job_logging/hx.yaml: info on stdout,
warnings and errors on stderr, all of it in the job's ``<job name>.log``. Outside Hydra (a notebook,
a test calling a loop directly) :func:`get` adds a plain stdout handler so the lines still show.
"""
from __future__ import annotations

import logging
import sys


class BelowWarning(logging.Filter):
    """Pass debug and info records only (the stdout handler; stderr takes the rest)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return record.levelno < logging.WARNING


class _Console(logging.Handler):
    """Info to the current sys.stdout, warnings and errors to the current sys.stderr (looked up at
    each record, so pytest's capture and redirected streams see them)."""

    def emit(self, record: logging.LogRecord) -> None:
        stream = sys.stderr if record.levelno >= logging.WARNING else sys.stdout
        try:
            stream.write(self.format(record) + "\n")
            stream.flush()
        except Exception:  # logging must never stop a run
            self.handleError(record)


def get(name: str) -> logging.Logger:
    """The logger for an hx module. When nobody configured logging (no Hydra: a notebook, a test),
    hx's lines still show through a console handler; Hydra's dictConfig replaces it with the job's."""
    top = logging.getLogger("hx")
    if not top.handlers:
        top.addHandler(_Console())
        top.setLevel(logging.INFO)
        top.propagate = False
    return logging.getLogger(name)
