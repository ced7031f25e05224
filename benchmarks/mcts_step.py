"""``mcts_step``: one real action on the chain (sample the models, tabulate them, search) in ms.

The chain at paper scale, as ``hx-run env=chain method=disagreement`` builds it: a static ensemble
of 5 MLPs of 4 x 256 tanh, fit once on a random walk, the variance reward and the experiment's
:class:`~hx.policies.mcts.MCTSPolicy` (sample, tabulate, search), at the root of a fresh episode
(the longest search). Two
planners: the supplement's 25 iterations x 10 random rollouts of depth 10 (``policy=mcts_supplement``)
and the default ``policy=mcts`` (25 iterations, exact leaf values). Beside them, measured in the
same rounds: the tabulation alone and one refit of the model (10 minibatch steps), the other cost of
every real step of a chain run (:mod:`benchmarks.chain_run` times a whole run).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from benchmarks.builders import build_model, compose_config, make_env
from benchmarks.timing import interleaved, scaled, stats
from hx.core.config import build, build_with
from hx.envs.finite import episode_horizon, one_hot_actions
from hx.policies.model_table import tabulate

CHAIN = ["env=chain", "method=disagreement"]  # the quickstart run; policy=mcts, scale=paper
POLICIES = {"supplement": "policy=mcts_supplement", "default": "policy=mcts"}


@dataclass(frozen=True)
class Sizes:
    overrides: list[str]
    walk: int  # random-walk transitions the model is fit on before timing
    repeats: int


FULL = Sizes(CHAIN, walk=400, repeats=15)
QUICK = Sizes([*CHAIN, "scale=smoke"], walk=60, repeats=3)


def random_walk(env, steps: int, seed: int = 0) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(obs, one-hot act, next_obs) of ``steps`` uniformly random actions, episodes back to back."""
    rng = np.random.default_rng(seed)
    n_actions = env.action_space.n
    obs, _ = env.reset(seed=seed)
    rows = []
    for _ in range(steps):
        action = int(rng.integers(n_actions))
        next_obs, _, terminated, truncated, _ = env.step(action)
        rows.append((obs, np.eye(n_actions, dtype=np.float32)[action], next_obs))
        obs = env.reset()[0] if terminated or truncated else next_obs
    return tuple(torch.as_tensor(np.stack(col), dtype=torch.float32) for col in zip(*rows, strict=True))


def run(*, quick: bool, device: torch.device) -> dict:
    """Time one action of each planner, the tabulation and a refit, in alternating rounds."""
    sizes = QUICK if quick else FULL
    cfg = compose_config(sizes.overrides)
    env = make_env(cfg)
    horizon = episode_horizon(env)
    obs_dim, n_actions = int(env.observation_space.shape[0]), int(env.action_space.n)
    model = build_model(cfg, obs_dim, n_actions, device)
    reward = build(cfg.reward)
    data = [t.to(device) for t in random_walk(env, sizes.walk)]
    model.fit(*data)
    observations = torch.as_tensor(env.unwrapped.observations(), dtype=torch.float32, device=device)
    planners = {
        name: build_with(compose_config([*sizes.overrides, choice]).policy, model=model, reward=reward,
                         observations=observations, action_space=env.action_space)
        for name, choice in POLICIES.items()
    }
    actions = one_hot_actions(n_actions, device=device)
    fns = {f"{name}_action": (lambda p=p: p.act(0, steps_left=horizon)) for name, p in planners.items()}
    fns["tabulate"] = lambda: tabulate(model.sample(), observations, actions, reward)
    fns["refit"] = lambda: model.fit(*data)
    rounds = interleaved(fns, repeats=sizes.repeats, device=device)
    ms = {name: scaled(stats(samples, "s"), 1e3, "ms") for name, samples in rounds.items()}
    policy = planners["supplement"].mcts
    env.close()
    return {
        "config": {"n_states": int(observations.shape[0]), "horizon": int(horizon),
                   "ensemble_size": model.ensemble_size, "hidden_sizes": list(model.hidden_sizes),
                   "iterations": policy.iterations, "rollouts": policy.rollouts, "depth": policy.depth,
                   "refit_steps": model.schedule.steps, "refit_batch": model.schedule.batch_size},
        "action_ms": ms["supplement_action"],
        "default_action_ms": ms["default_action"],
        "tabulate_ms": ms["tabulate"],
        "refit_ms": ms["refit"],
    }
