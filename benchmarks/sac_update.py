"""``sac_update``: gradient steps per second of the exploration SAC's update, against its GEMM floor.

The agent is what ``env=antmaze method=ours scale=small`` trains (29-d states, 8-d actions, 256 x 256
networks, batch 256, MAX's penalty and clipping), on a replay of random transitions. Three optimizer
settings alternate in the same rounds: torch's default Adam (a Python loop over tensors, what SB3
builds by default), ``foreach`` and ``fused`` (what hx builds, hx.policies.sac_agent). All three are
the same algorithm; ``fused_vs_loop`` is the speed-up of hx's setting.

The floor is the update's matrix products alone at this machine's rate on exactly those shapes
(benchmarks.gemm): the actor's forward and backward on the batch, its forward on the next states,
the target critics' forward, the critics' forward and backward on the stored actions, and their
forward and backward on the actor's actions down to those actions (for the actor's loss).
``update_vs_gemm_floor`` is how far above it one update is (1 = nothing but GEMMs).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from gymnasium import spaces

from benchmarks.gemm import Gemm, GemmRunner, forward_gemms, train_gemms
from benchmarks.timing import interleaved, inverted, ratio, stats
from hx.policies.explore_sac import ExploreSAC
from hx.policies.imagination_env import ImaginationVecEnv
from hx.policies.sac_agent import SACSettings, make_sac, real_replay


@dataclass(frozen=True)
class Sizes:
    obs_dim: int
    act_dim: int
    hidden: int
    batch: int
    updates: int  # gradient steps per timed round
    repeats: int


FULL = Sizes(obs_dim=29, act_dim=8, hidden=256, batch=256, updates=50, repeats=7)
QUICK = Sizes(obs_dim=5, act_dim=2, hidden=16, batch=16, updates=3, repeats=2)
OPTIMIZERS = {"loop": {"foreach": False, "fused": False}, "foreach": {"foreach": True, "fused": False},
              "fused": {"foreach": False, "fused": True}}


def update_gemms(s: Sizes) -> list[Gemm]:
    """The matrix products of one SAC update (module docstring), biases and elementwise work aside."""
    actor = [(s.obs_dim, s.hidden), (s.hidden, s.hidden), (s.hidden, 2 * s.act_dim)]  # mu and log_std heads as one
    critic = [(s.obs_dim + s.act_dim, s.hidden), (s.hidden, s.hidden), (s.hidden, 1)]
    gemms = train_gemms(1, s.batch, actor) + forward_gemms(1, s.batch, actor)  # actor loss; next actions
    gemms += forward_gemms(2, s.batch, critic)  # target critics
    gemms += train_gemms(2, s.batch, critic)  # critic loss
    gemms += [*train_gemms(2, s.batch, critic),
              Gemm(2, s.batch, s.hidden, critic[0][0], transpose_b=True)]  # Q(s, pi(s))
    return gemms


def _agent(s: Sizes, options: dict, device: torch.device):
    box = spaces.Box(-50.0, 50.0, (s.obs_dim,), np.float32)
    env = ImaginationVecEnv(box, spaces.Box(-1.0, 1.0, (s.act_dim,), np.float32), n_actors=8, horizon=5)
    settings = SACSettings(batch_size=s.batch, hidden_sizes=[s.hidden, s.hidden], buffer_size=4096)
    torch.manual_seed(0)
    agent = make_sac(env, settings, device=device, cls=ExploreSAC, policy_penalty=1e-3, grad_clip=5.0)
    for optimizer in (agent.actor.optimizer, agent.critic.optimizer):
        for group in optimizer.param_groups:
            group.update(options)
    rng = np.random.default_rng(0)
    n = 4096
    obs = rng.standard_normal((n, s.obs_dim), dtype=np.float32)
    act = rng.uniform(-1, 1, (n, s.act_dim)).astype(np.float32)
    agent.replay_buffer = real_replay(agent, obs, act, rng.standard_normal(n, dtype=np.float32), obs + 0.01)
    return agent


def run(*, quick: bool, device: torch.device) -> dict:
    """Time rounds of ``updates`` SAC gradient steps under each optimizer setting, alternately."""
    s = QUICK if quick else FULL
    agents = {name: _agent(s, options, device) for name, options in OPTIMIZERS.items()}
    fns = {name: (lambda a=a: a.train(gradient_steps=s.updates, batch_size=s.batch)) for name, a in agents.items()}
    floor = GemmRunner(update_gemms(s), device)
    fns["gemm_floor"] = lambda: [floor.run() for _ in range(s.updates)]
    rounds = interleaved(fns, repeats=s.repeats, device=device)
    rate = {name: inverted(stats(samples, "s"), s.updates, "updates/s") for name, samples in rounds.items()}
    return {
        "config": {"obs_dim": s.obs_dim, "act_dim": s.act_dim, "hidden": s.hidden, "batch_size": s.batch,
                   "updates_per_round": s.updates, "gflop_per_update": floor.flops / 1e9},
        "loop_updates_per_s": rate["loop"],
        "foreach_updates_per_s": rate["foreach"],
        "fused_updates_per_s": rate["fused"],
        "gemm_floor_updates_per_s": rate["gemm_floor"],
        "fused_vs_loop": ratio(rounds["loop"], rounds["fused"]),
        "update_vs_gemm_floor": ratio(rounds["fused"], rounds["gemm_floor"]),
    }
