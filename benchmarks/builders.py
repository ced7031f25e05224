"""hx's own objects for the benchmarks, built from the real config tree as ``hx-run`` builds them.

A benchmark names config overrides (``env=halfcheetah``, ``model=generator``, ``scale=smoke``, ...)
and gets the composed config and the objects hx would build from it, so a change to a config or a
class is benchmarked as it ships.
"""
from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import torch
from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

import hx.envs  # noqa: F401  (registers the hx/ envs)
from hx import config_dir
from hx.core.config import build, env_kwargs


def compose_config(overrides: Sequence[str]) -> DictConfig:
    """The config ``hx-run <overrides>`` would run (without the hydra node)."""
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose(config_name="config", overrides=list(overrides))


def make_env(cfg: DictConfig) -> gym.Env:
    """The config's env, made as the experiments make it."""
    return gym.make(cfg.env.id, **env_kwargs(cfg.env))


def fit_steps(steps: int) -> list[str]:
    """Overrides that make every ``model.fit`` call exactly ``steps`` gradient steps, continuing
    training (the benchmarks time the real ``fit`` and divide by its steps)."""
    return ["model.fit.epochs=null", f"model.fit.steps={steps}", "model.fit.from_scratch=false"]


def build_model(cfg: DictConfig, obs_dim: int, act_dim: int, device: torch.device):
    """The config's dynamics model for an env of these dimensions."""
    return build(cfg.model, obs_dim=obs_dim, act_dim=act_dim, device=device)


def env_dims(env: gym.Env) -> tuple[int, int]:
    """(obs_dim, act_dim) of a flat-Box env."""
    return int(env.observation_space.shape[0]), int(env.action_space.shape[0])


def random_transitions(env: gym.Env, n: int, seed: int = 0) -> tuple[torch.Tensor, ...]:
    """``n`` transitions ``(obs, act, next_obs)`` with actions uniform in the env's Box and next
    states ``obs + noise``: the model's timings do not depend on what the data say, only on its shape.
    """
    obs_dim, act_dim = env_dims(env)
    rng = np.random.default_rng(seed)
    low, high = env.action_space.low, env.action_space.high
    obs = rng.standard_normal((n, obs_dim)).astype(np.float32)
    act = rng.uniform(low, high, (n, act_dim)).astype(np.float32)
    next_obs = obs + 0.1 * rng.standard_normal((n, obs_dim)).astype(np.float32)
    return tuple(torch.from_numpy(t) for t in (obs, act, next_obs))
