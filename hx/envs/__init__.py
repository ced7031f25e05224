"""Environments of hx, registered with gymnasium as ``hx/<Name>-v0``, and their coverage metrics.

Importing this package registers the envs (idempotently), after which
``gymnasium.make("hx/Chain-v0", n_states=10)`` works; ``gymnasium.make("hx.envs:hx/Chain-v0")``
imports it on the fly. The continuous envs are registered by entry-point string, so their modules
(and mujoco and gymnasium-robotics, optional: ``hx[mujoco]``, ``hx[robotics]``) load on first
``make``; ``import hx`` and the chain never import either. Every continuous env never terminates on
its own; the TimeLimit of its yaml (``env.max_episode_steps``) truncates it. Each env's id, entry
point and TimeLimit are read from its ``conf/env/<name>.yaml`` (:func:`register_from_config`).
"""
from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path
from typing import Any

import gymnasium
import yaml

from hx import config_dir
from hx.envs.chain import ChainEnv
from hx.envs.coverage import ChainCoverage

CHAIN_ID = "hx/Chain-v0"
GRID_ID = "hx/Grid-v0"
ACROBOT_ID = "hx/Acrobot-v0"
ANTMAZE_ID = "hx/AntMaze-v0"
HAND_BLOCK_ID = "hx/HandBlock-v0"
HALFCHEETAH_ID = "hx/HalfCheetah-v0"


#: Optional packages an env may need (``env.requires`` in conf/env/): import name -> (the name pip
#: installs, the hx extra that brings it). Neither is imported by ``import hx`` or by the chain.
OPTIONAL = {"mujoco": ("mujoco", "mujoco"), "gymnasium_robotics": ("gymnasium-robotics", "robotics")}


class MissingDependency(ImportError):
    """An env needs an optional package that is not installed; the message says how to install it."""


def install_hint(env_name: str, package: str) -> str:
    """One line: ``env=<env_name> needs <package>: pip install 'hx[<extra>]'``."""
    dist, extra = OPTIONAL.get(package, (package, None))
    how = f"pip install 'hx[{extra}]'" if extra else f"pip install {dist}"
    return f"env={env_name} needs {dist}: {how}"


def is_installed(package: str) -> bool:
    """Whether ``package`` can be imported, found without importing it (mujoco's import is slow)."""
    try:
        return importlib.util.find_spec(package) is not None
    except (ImportError, ValueError):  # a finder that refuses it, or a half-removed module
        return False


def import_robotics(env_name: str) -> Any:
    """Import gymnasium_robotics for ``env=<env_name>``, or raise :class:`MissingDependency`.

    Its import prints a notice about the Adroit envs' rewards to stderr (a plain ``print``, not a
    ``warnings`` warning), which is left alone.
    """
    try:
        import gymnasium_robotics
    except ImportError as err:
        raise MissingDependency(install_hint(env_name, "gymnasium_robotics")) from err
    return gymnasium_robotics


def env_class(env_id: str) -> Any:
    """The class behind a registered env id (its entry point), or None when it is not a class;
    raises :class:`hx.core.params.ConfigError` for an id nothing is registered under."""
    from hx.core.params import ConfigError

    try:
        entry = gymnasium.spec(env_id).entry_point
    except gymnasium.error.Error as err:
        raise ConfigError(f"env.id={env_id!r} is not allowed: no gymnasium env is registered under it ({err}).",
                          key="env.id") from None
    if isinstance(entry, str):
        module, _, name = entry.partition(":")
        return getattr(importlib.import_module(module), name, None)
    return entry


def _register(env_id: str, entry_point: str, **kwargs: Any) -> None:
    """Register ``env_id`` unless it is already registered (re-imports, reloads)."""
    if env_id not in gymnasium.envs.registry:
        gymnasium.register(id=env_id, entry_point=entry_point, **kwargs)


def register_from_config(conf: str | Path | None = None) -> list[str]:
    """Register every env that a ``conf/env/*.yaml`` defines: its ``env.id`` at its ``env.entry_point``,
    with its ``env.max_episode_steps`` as the TimeLimit (none for the finite envs, which truncate
    themselves). The yaml is the one place these are written; a yaml without an ``entry_point``
    (``antmaze_wide``, ``chain_supplement``) reuses another's id. Returns the ids registered."""
    ids = []
    for path in sorted((Path(conf or config_dir()) / "env").glob("*.yaml")):
        env = (yaml.safe_load(path.read_text()) or {}).get("env") or {}
        if "entry_point" not in env:
            continue
        limit = {"max_episode_steps": int(env["max_episode_steps"])} if "max_episode_steps" in env else {}
        _register(env["id"], env["entry_point"], **limit)
        ids.append(env["id"])
    return ids


register_from_config()

__all__ = [
    "ACROBOT_ID",
    "ANTMAZE_ID",
    "CHAIN_ID",
    "GRID_ID",
    "HALFCHEETAH_ID",
    "HAND_BLOCK_ID",
    "OPTIONAL",
    "ChainCoverage",
    "ChainEnv",
    "MissingDependency",
    "import_robotics",
    "install_hint",
    "is_installed",
]
