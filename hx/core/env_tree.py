"""The envs inside a made gymnasium env: its innermost env and every env that one holds.

Some of hx's envs hold another gymnasium env as an attribute (the Ant Maze holds gymnasium-robotics'
maze env, the hand its MuJoCo env), so reaching every generator or MuJoCo model of a run's env means
walking below ``env.unwrapped`` too. The walk is written here once (hx.core.rng_state saves their
generators; hx.experiments.video finds their MuJoCo models).
"""
from __future__ import annotations

from typing import Any


def envs_within(env: Any) -> list:
    """``env.unwrapped`` and every gymnasium env it holds, breadth first, each once."""
    import gymnasium as gym  # here: the core's other modules need no gymnasium at import

    found: list[gym.Env] = []
    todo = [env.unwrapped]
    while todo:
        e = todo.pop(0)
        if any(e is f for f in found):
            continue
        found.append(e)
        todo.extend(v.unwrapped for v in vars(e).values() if isinstance(v, gym.Env))
    return found
