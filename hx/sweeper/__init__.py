"""``hydra/sweeper=hx_optuna``: the Hydra sweeper whose trials are hx jobs (docs/tuning.md).

Hydra's plugin scan finds ``hydra_plugins.hx_tune`` (a thin subclass of
:class:`hx.sweeper.study_sweeper.StudySweeper`). What a study searches and how a trial is scored
live one layer down, in :mod:`hx.tune`, which ``hx-report lr_search`` reads too.

    study_sweeper.py  the sweeper: studies x trials x jobs, launched through the configured launcher
    trials.py         one trial: its MLflow run under the sweep's parent, its jobs, its result
"""
