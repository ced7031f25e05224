"""Experiments: the loops. ``conf/experiment/*.yaml`` names each one's class in ``_target_``
(:class:`hx.experiments.base.Experiment`); the job's lifecycle (:func:`hx.run.lifecycle.run_tracked`)
runs it inside the job's MLflow run."""
