"""``imagination``: imagined transitions per second of hx's model-backed SB3 VecEnv.

:class:`~hx.sb3.imagination_env.ImaginationVecEnv` at paper scale (``scale.imagination``:
128 actors) in the paper-scale static ensemble of :mod:`benchmarks.ensemble_step` (E=32 x 4 x 512)
with the variance reward, stepped with random actions through whole imagined episodes (50 steps,
the last one resetting to real states) exactly as SB3 steps it. Reference, in alternating rounds:
the GEMMs of the same forward passes run alone (``imagination_vs_gemm_floor``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from benchmarks.builders import build_model, compose_config, env_dims, make_env, random_transitions
from benchmarks.ensemble_step import PAPER, SMOKE
from benchmarks.gemm import GemmRunner, forward_gemms
from benchmarks.timing import interleaved, inverted, ratio, scaled, stats
from hx.core.config import build
from hx.sb3.imagination_env import ImaginationVecEnv


@dataclass(frozen=True)
class Sizes:
    overrides: list[str]
    rows: int  # real states to start from
    repeats: int  # timed imagined episodes


FULL = Sizes(PAPER, rows=10_000, repeats=5)
QUICK = Sizes(SMOKE, rows=256, repeats=3)


def run(*, quick: bool, device: torch.device) -> dict:
    """Time whole imagined episodes of all actors and the forward GEMMs they contain."""
    sizes = QUICK if quick else FULL
    cfg = compose_config(sizes.overrides)
    env = make_env(cfg)
    model = build_model(cfg, *env_dims(env), device)
    obs, act, next_obs = (t.to(device) for t in random_transitions(env, sizes.rows))
    model.input_norm.fit(torch.cat([obs, act], 1))  # the statistics a refit would leave
    model.output_norm.fit(next_obs - obs)
    n_actors, horizon = int(cfg.scale.imagination.n_actors), int(cfg.scale.imagination.horizon)
    venv = ImaginationVecEnv(env.observation_space, env.action_space, n_actors=n_actors, horizon=horizon)
    venv.set_models(model.sample(), build(cfg.reward), obs)
    rng = np.random.default_rng(0)
    actions = rng.uniform(env.action_space.low, env.action_space.high,
                          (horizon, n_actors, env.action_space.shape[0])).astype(np.float32)
    env.close()

    def episode() -> None:
        venv.reset()
        for a in actions:
            venv.step(a)

    floor = GemmRunner(forward_gemms(model.ensemble_size, n_actors, model.shapes), device)  # one step's

    def floor_episode() -> None:
        for _ in range(horizon):
            floor.run()

    rounds = interleaved({"floor": floor_episode, "episode": episode}, repeats=sizes.repeats, device=device)
    transitions = n_actors * horizon
    episode_stats = stats(rounds["episode"], "s")
    return {
        "config": {"n_actors": n_actors, "horizon": horizon, "ensemble_size": model.ensemble_size,
                   "hidden_sizes": list(model.hidden_sizes), "reward": cfg.reward.name},
        "transitions_per_s": inverted(episode_stats, transitions, "transitions/s"),
        "step_ms": scaled(episode_stats, 1e3 / horizon, "ms"),
        "gemm_floor_step_ms": scaled(stats(rounds["floor"], "s"), 1e3 / horizon, "ms"),
        "imagination_vs_gemm_floor": ratio(rounds["episode"], rounds["floor"]),
    }
