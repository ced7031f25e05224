"""``sac_update``: gradient steps per second of the exploration SAC's update, against its GEMM floors.

The agent is what ``env=antmaze method=ours scale=small`` trains (29-d states, 8-d actions, 256 x 256
networks, batch 256, MAX's penalty and clipping), on a replay of random transitions. In the same
rounds: hx's update as built (``fused``: twin critics batched, hx.sb3.batched_critic, fused
Adam), the same with SB3's separate critic MLPs (``separate``: ``policy.agent.batched_critics=false``)
and hx's update under torch's default Adam (``loop``: a Python loop over tensors, what SB3 builds by
default) and ``foreach`` Adam. All compute the same update; ``fused_vs_loop`` is the optimizer's
share, ``batched_vs_separate`` the batched critics'.

Two floors, each the matrix products alone at this machine's rate on exactly those shapes
(benchmarks.gemm):

- **separate** (``update_gemms``): the products of SB3's ``SAC.train`` as hx computed it before the
  critics were batched: the actor's forward and backward on the batch, its forward on the next
  states, each target critic's forward, each critic's forward and backward on the stored actions,
  and each critic's forward and backward on the actor's actions down to those actions (for the
  actor's loss; SB3 also computes the critics' weight gradients there, and discards them), every
  critic a 2-D product of its own;
- **batched** (``batched_update_gemms``): the products hx's update computes: the critics as one
  batched product per layer, their one-output layer in the layouts hx.sb3.q_head passes, and no
  critic weight gradients in the actor's loss (the critics are frozen there, their first layer split
  into its state and its action part, so that the gradient is computed for the action columns only).

``update_vs_gemm_floor`` is hx's update over the separate floor (1 = as fast as today's products
alone), ``update_vs_batched_floor`` over its own products' floor; ``achieved_gflops`` the rate of
the products hx's update computes, per second of the whole update.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from gymnasium import spaces

from benchmarks.gemm import Gemm, GemmRunner, Shapes, forward_gemms, train_gemms
from benchmarks.timing import interleaved, inverted, ratio, scaled, stats
from hx.sb3.explore_sac import ExploreSAC
from hx.sb3.imagination_env import ImaginationVecEnv
from hx.sb3.sac_agent import SACSettings, make_sac, real_replay


@dataclass(frozen=True)
class Sizes:
    obs_dim: int
    act_dim: int
    hidden: int
    batch: int
    updates: int  # gradient steps per timed round
    repeats: int

    @property
    def actor(self) -> Shapes:
        return [(self.obs_dim, self.hidden), (self.hidden, self.hidden), (self.hidden, 2 * self.act_dim)]  # mu, log_std

    @property
    def critic(self) -> Shapes:
        return [(self.obs_dim + self.act_dim, self.hidden), (self.hidden, self.hidden), (self.hidden, 1)]


FULL = Sizes(obs_dim=29, act_dim=8, hidden=256, batch=256, updates=50, repeats=7)
QUICK = Sizes(obs_dim=5, act_dim=2, hidden=16, batch=16, updates=3, repeats=2)
CRITICS = 2
# name: (batched critics, Adam's settings)
AGENTS = {"fused": (True, {"foreach": False, "fused": True}), "separate": (False, {"foreach": False, "fused": True}),
          "loop": (True, {"foreach": False, "fused": False}), "foreach": (True, {"foreach": True, "fused": False})}


def _actor_gemms(s: Sizes) -> list[Gemm]:
    return train_gemms(1, s.batch, s.actor) + forward_gemms(1, s.batch, s.actor)  # actor loss; next actions


def _down_to_actions(members: int, s: Sizes, columns: int) -> Gemm:
    """dX of the critics' first layer over ``columns`` of its input: the gradient that reaches the
    actor's actions (SB3 computes it for every input column, hx for the action columns alone)."""
    return Gemm(members, s.batch, s.hidden, columns, transpose_b=True)


def update_gemms(s: Sizes) -> list[Gemm]:
    """The products of one update with SB3's separate critics (module docstring), biases and
    elementwise work aside."""
    per_critic = (forward_gemms(1, s.batch, s.critic)  # target critic
                  + train_gemms(1, s.batch, s.critic)  # critic loss
                  + train_gemms(1, s.batch, s.critic) + [_down_to_actions(1, s, s.critic[0][0])])  # Q(s, pi(s))
    return _actor_gemms(s) + per_critic * CRITICS


def _head_gemms(s: Sizes) -> tuple[Gemm, Gemm, Gemm]:
    """The critics' one-output layer as hx.sb3.q_head lays it out: forward ``x w`` with ``w`` a
    transposed (n, 1, h) view, ``dW`` as ``dY^T x``, ``dX = dY w^T`` (a product over one column)."""
    return (Gemm(CRITICS, s.batch, s.hidden, 1, transpose_b=True), Gemm(CRITICS, 1, s.batch, s.hidden),
            Gemm(CRITICS, s.batch, 1, s.hidden))


def batched_update_gemms(s: Sizes) -> list[Gemm]:
    """The products of one update of hx's batched critics, frozen in the actor's loss."""
    hidden = s.critic[:-1]
    forward, head_dw, head_dx = _head_gemms(s)
    target = [*forward_gemms(CRITICS, s.batch, hidden), forward]
    critic_loss = [*train_gemms(CRITICS, s.batch, hidden), forward, head_dw, head_dx]
    first_split = [Gemm(CRITICS, s.batch, s.obs_dim, s.hidden), Gemm(CRITICS, s.batch, s.act_dim, s.hidden)]
    frozen = (first_split + forward_gemms(CRITICS, s.batch, hidden[1:]) + [forward, head_dx]
              + [Gemm(CRITICS, s.batch, o, i, transpose_b=True) for i, o in hidden[1:]]  # dX only
              + [_down_to_actions(CRITICS, s, s.act_dim)])
    return _actor_gemms(s) + target + critic_loss + frozen


def _agent(s: Sizes, batched: bool, options: dict, device: torch.device):
    box = spaces.Box(-50.0, 50.0, (s.obs_dim,), np.float32)
    env = ImaginationVecEnv(box, spaces.Box(-1.0, 1.0, (s.act_dim,), np.float32), n_actors=8, horizon=5)
    settings = SACSettings(batch_size=s.batch, hidden_sizes=[s.hidden, s.hidden], buffer_size=4096)
    torch.manual_seed(0)
    agent = make_sac(env, settings, device=device, cls=ExploreSAC, policy_penalty=1e-3, grad_clip=5.0,
                     batched_critics=batched)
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
    """Time rounds of ``updates`` SAC gradient steps of every agent and both floors, alternately."""
    s = QUICK if quick else FULL
    agents = {name: _agent(s, batched, options, device) for name, (batched, options) in AGENTS.items()}
    fns = {name: (lambda a=a: a.train(gradient_steps=s.updates, batch_size=s.batch)) for name, a in agents.items()}
    floors = {"gemm_floor": GemmRunner(update_gemms(s), device),
              "batched_gemm_floor": GemmRunner(batched_update_gemms(s), device)}
    for name, floor in floors.items():
        fns[name] = lambda f=floor: [f.run() for _ in range(s.updates)]
    # hx's update and the floors first in each round, side by side: the per-round ratios of the
    # target pair their two timings a second apart, where the machine's speed has had least time to drift
    order = ["fused", *floors, *(name for name in AGENTS if name != "fused")]
    rounds = interleaved({name: fns[name] for name in order}, repeats=s.repeats, device=device)
    rate = {name: inverted(stats(samples, "s"), s.updates, "updates/s") for name, samples in rounds.items()}
    flop = {name: floor.flops for name, floor in floors.items()}
    return {
        "config": {"obs_dim": s.obs_dim, "act_dim": s.act_dim, "hidden": s.hidden, "batch_size": s.batch,
                   "updates_per_round": s.updates, "gflop_per_update": flop["gemm_floor"] / 1e9,
                   "batched_gflop_per_update": flop["batched_gemm_floor"] / 1e9},
        **{f"{name}_updates_per_s": rate[name] for name in (*AGENTS, *floors)},
        "achieved_gflops": scaled(rate["fused"], flop["batched_gemm_floor"] / 1e9, "GFLOP/s"),
        "gemm_gflops": scaled(rate["gemm_floor"], flop["gemm_floor"] / 1e9, "GFLOP/s"),
        "batched_gemm_gflops": scaled(rate["batched_gemm_floor"], flop["batched_gemm_floor"] / 1e9, "GFLOP/s"),
        "fused_vs_loop": ratio(rounds["loop"], rounds["fused"]),
        "batched_vs_separate": ratio(rounds["separate"], rounds["fused"]),
        "update_vs_gemm_floor": ratio(rounds["fused"], rounds["gemm_floor"]),
        "update_vs_batched_floor": ratio(rounds["fused"], rounds["batched_gemm_floor"]),
        "separate_vs_gemm_floor": ratio(rounds["separate"], rounds["gemm_floor"]),
    }
