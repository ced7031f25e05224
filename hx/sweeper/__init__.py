"""``hydra/sweeper=hx_optuna``: the Hydra sweeper whose trials are hx jobs (docs/tuning.md).

Hydra's plugin scan finds ``hydra_plugins.hx_tune`` (a thin subclass of
:class:`hx.sweeper.optuna_sweeper.OptunaSweeper`). What a search searches and how a trial is scored
live one layer down, in :mod:`hx.tune`, which ``hx-report lr`` reads too.

    optuna_sweeper.py  the sweeper: searches x trials x jobs, launched through the configured launcher
    trials.py          one trial: its MLflow run under the sweep's parent, its jobs, its result
"""
