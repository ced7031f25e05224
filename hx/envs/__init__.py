"""Environments of hx, registered with gymnasium as ``hx/<Name>-v0``, and their coverage metrics.

Importing this package registers the envs (idempotently), after which
``gymnasium.make("hx/Chain-v0", n_states=10)`` works; ``gymnasium.make("hx.envs:hx/Chain-v0")``
imports it on the fly. The continuous envs are registered by entry-point string, so their modules
(and mujoco and gymnasium-robotics, optional: ``hx[mujoco]``, ``hx[robotics]``) load on first
``make``; ``import hx`` and the chain never import either. Every continuous env never terminates on its own; the TimeLimit set here truncates it.
"""
from __future__ import annotations

import importlib
import importlib.util
from typing import Any

import gymnasium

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
    raises :class:`hx.params.ConfigError` for an id nothing is registered under."""
    from hx.params import ConfigError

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


# The finite envs truncate themselves after their episode_length; no TimeLimit wrapper (max_episode_steps).
_register(CHAIN_ID, "hx.envs.chain:ChainEnv")
_register(GRID_ID, "hx.envs.grid:GridEnv")
_register(ACROBOT_ID, "hx.envs.acrobot:ContinuousAcrobotEnv", max_episode_steps=500)
_register(ANTMAZE_ID, "hx.envs.antmaze:AntMazeExploreEnv", max_episode_steps=300)
_register(HAND_BLOCK_ID, "hx.envs.hand_block:HandBlockExploreEnv", max_episode_steps=300)
_register(HALFCHEETAH_ID, "hx.envs.halfcheetah:HalfCheetahFloat32Env", max_episode_steps=1000)

__all__ = [
    "ACROBOT_ID",
    "ANTMAZE_ID",
    "CHAIN_ID",
    "GRID_ID",
    "HALFCHEETAH_ID",
    "HAND_BLOCK_ID",
    "ChainCoverage",
    "ChainEnv",
    "OPTIONAL",
    "MissingDependency",
    "import_robotics",
    "install_hint",
    "is_installed",
]
