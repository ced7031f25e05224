"""What a run needs to be reproduced, recorded with it: the code's commit, package versions, the
resolved config and overrides, threads and device, and MLflow's standard source and user tags."""
from __future__ import annotations

import getpass
import json
import os
import platform
import sys
from importlib import metadata
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from hx.core import code_version

PACKAGES = ("hx", "torch", "numpy", "gymnasium", "hydra-core", "omegaconf", "mlflow-skinny", "mlflow", "mujoco",
            "stable-baselines3", "gymnasium-robotics", "optuna")
#: Environment variables that change how many threads the numerical libraries use, hence results.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def git_commit(where: str | os.PathLike) -> str:
    """The commit of the code in ``where`` (the imported hx's folder): ``<sha>``, ``<sha>-dirty`` when the
    code (``hx/``, ``conf/``, ``hydra_plugins/``) differs from it, or ``unknown`` where no checkout
    tracks ``where`` (an installed copy). See :mod:`hx.core.code_version`."""
    return code_version.commit_of(where)


def package_versions() -> dict[str, str]:
    versions = {"python": sys.version.split()[0]}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def runtime(device: str) -> dict[str, str]:
    """The job's machine-side settings that change numbers: torch's thread counts, the thread
    variables as set, the device actually used, the host. Logged as ``runtime.*`` params."""
    import torch

    from hx.core.utils import resolve_device

    used = resolve_device(device)
    info = {
        "runtime.torch_threads": str(torch.get_num_threads()),
        "runtime.torch_interop_threads": str(torch.get_num_interop_threads()),
        "runtime.device": str(used),
        "runtime.host": platform.node(),
        "runtime.cpu_count": str(os.cpu_count()),
    }
    if used.type == "cuda":
        info["runtime.gpu"] = torch.cuda.get_device_name(used)
    for name in THREAD_VARIABLES:
        info[f"runtime.{name}"] = os.environ.get(name, "unset")
    return info


def source_tags(commit: str) -> dict[str, str]:
    """MLflow's standard tags (mlflow.source.*, mlflow.user), which the UI shows in its columns."""
    from mlflow.utils.mlflow_tags import MLFLOW_GIT_COMMIT, MLFLOW_SOURCE_NAME, MLFLOW_SOURCE_TYPE, MLFLOW_USER

    try:
        user = getpass.getuser()
    except (KeyError, OSError):  # no passwd entry (some containers)
        user = "unknown"
    tags = {MLFLOW_SOURCE_NAME: "hx-run", MLFLOW_SOURCE_TYPE: "LOCAL", MLFLOW_USER: user}
    if commit != "unknown":
        tags[MLFLOW_GIT_COMMIT] = commit.removesuffix("-dirty")
    return tags


def write_run_files(out_dir: Path, cfg: DictConfig, overrides: list[str]) -> list[Path]:
    """The files that make a run reproducible: resolved config, overrides, versions."""
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {
        "config.yaml": OmegaConf.to_yaml(cfg, resolve=True),
        "overrides.yaml": OmegaConf.to_yaml(OmegaConf.create(overrides)),
        "versions.json": json.dumps(package_versions(), indent=2),
    }
    paths = []
    for name, text in files.items():
        path = out_dir / name
        path.write_text(text)
        paths.append(path)
    return paths
