"""Tuning: searches (Optuna's studies) whose trials are hx jobs: what the supplement's learning-rate
search searches and how it scores a trial (docs/tuning.md).

``hx-run -m paper=lr_search`` selects ``hydra/sweeper=hx_optuna``, the sweeper of
:mod:`hx.sweeper`, which runs one search per method; each trial samples the searched learning
rates and launches one hx job per env (and seed) through the configured Hydra launcher. This package
is what the sweeper and ``hx-report lr_search`` share:

    plan.py     the sweep's overrides split into searches and each trial's jobs
    space.py    what is searched: key, log-uniform bounds, when the key matters for a job
    score.py    a job's final exploration metric -> its normalised score; the trial's objective
    storage.py  the Optuna storage beside the MLflow store, its searches, trial bookkeeping, heartbeats
"""
from __future__ import annotations

INSTALL_HINT = "pip install 'hx[tune]'"


def import_optuna():
    """The ``optuna`` module, imported on first use (``hx-run`` without a search never needs it)."""
    try:
        import optuna
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError(f"the learning-rate search (hydra/sweeper=hx_optuna) needs Optuna: {INSTALL_HINT}") from err
    import warnings

    optuna.logging.set_verbosity(optuna.logging.WARNING)  # hx prints its own line per trial
    # heartbeats, fail_stale_trials and TPE's constant_liar are marked experimental
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    # hx's sweeper asks and tells, and records the heartbeats itself (hx.tune.storage.Heartbeats)
    warnings.filterwarnings("ignore", message="Heartbeat of storage is supposed to be used", category=UserWarning)
    return optuna
