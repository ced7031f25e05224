"""Environments of hx, registered with gymnasium as ``hx/<Name>-v0``, and their coverage metrics.

Importing this package registers the envs (idempotently), after which
``gymnasium.make("hx/Chain-v0", n_states=10)`` works; ``gymnasium.make("hx.envs:hx/Chain-v0")``
imports it on the fly.
"""
from __future__ import annotations

import gymnasium

from hx.envs.chain import ChainEnv
from hx.envs.coverage import ChainCoverage

CHAIN_ID = "hx/Chain-v0"


def _register(env_id: str, entry_point: str) -> None:
    """Register ``env_id`` unless it is already registered (re-imports, reloads)."""
    if env_id not in gymnasium.envs.registry:
        gymnasium.register(id=env_id, entry_point=entry_point)


# The env truncates itself after its episode_length; no TimeLimit wrapper (max_episode_steps).
_register(CHAIN_ID, "hx.envs.chain:ChainEnv")

__all__ = ["CHAIN_ID", "ChainCoverage", "ChainEnv"]
