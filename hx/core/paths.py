"""Where hx keeps a job's own files (the config tree's location is :func:`hx.config_dir`)."""
from __future__ import annotations

from pathlib import Path


def hx_dir(out_dir: str | Path) -> Path:
    """Where hx keeps its files in a job's output directory: the MLflow run id, checkpoints, the
    reproducibility files, figures and videos before they are logged."""
    return Path(out_dir) / "hx"
