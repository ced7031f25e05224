"""The state of every random number generator a run draws from, to save and restore exactly:
the process-wide ones (python, numpy's legacy global, torch CPU and CUDA), single numpy/torch
Generators, and a gymnasium env's own (and those of the envs inside it)."""
from __future__ import annotations

import random
from typing import Any

import numpy as np
import torch

from hx.core.env_tree import envs_within


def global_rng_state() -> dict:
    """The process-wide generators: python's, numpy's legacy global one, torch's (CPU, CUDA)."""
    state = {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state()}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        state["cuda"] = torch.cuda.get_rng_state_all()
    return state


def set_global_rng_state(state: dict) -> None:
    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def generator_state(gen: np.random.Generator | torch.Generator) -> Any:
    """The state of a numpy Generator (its bit generator's dict) or a torch Generator (a tensor)."""
    if isinstance(gen, torch.Generator):
        return gen.get_state()
    return gen.bit_generator.state


def set_generator_state(gen: np.random.Generator | torch.Generator, state: Any) -> None:
    if isinstance(gen, torch.Generator):
        gen.set_state(state)
    else:
        gen.bit_generator.state = state


def env_rng_state(env) -> dict:
    """The generators of a gymnasium env (and of the envs inside it) that a reset or an
    action-space sample draws from."""
    return {"envs": [None if e._np_random is None else generator_state(e._np_random) for e in envs_within(env)],
            "action_space": generator_state(env.action_space.np_random)}


def set_env_rng_state(env, state: dict) -> None:
    envs = envs_within(env)
    if len(envs) != len(state["envs"]):
        raise ValueError(f"checkpoint holds the generators of {len(state['envs'])} envs, this env has {len(envs)}")
    for e, s in zip(envs, state["envs"], strict=True):
        if s is not None:
            set_generator_state(e.np_random, s)
    set_generator_state(env.action_space.np_random, state["action_space"])
