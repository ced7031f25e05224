"""The run: one hx-run job from start to end - the job Hydra launched (``job``), its MLflow run from
open to close (``lifecycle``), resuming it (``resume``), what reproduces it (``provenance``), the
store's answers checked first (``store_checks``), a sweep's parent run (``sweep_parent``), what it compares
(``sweep_spec``) and its per-group mean curves (``sweep_curves``), where a
sweep runs and how it ended (``sweep_state``), a sweep's failed jobs (``failures``) and
``dry_run=true``."""
