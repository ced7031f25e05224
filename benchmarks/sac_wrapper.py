"""``sac_wrapper_overhead``: SB3 SAC env steps per second behind hx's reward wrapper vs plain SAC.

Both agents are SB3 SACs built by hx (:func:`~hx.sb3.sac_agent.make_sac`, the exploration
methods' ``sac=exp`` set: batch 4096, 256 x 256) on HalfCheetah, trained by SB3's own ``learn`` with
one update per env step; one steps the env as it is, the other steps it behind
:class:`~hx.sb3.reward_wrapper.IntrinsicRewardWrapper`, whose reward is the variance of the
paper-scale static ensemble (E=32 x 4 x 512) at every transition, as ``policy=sac_reward`` runs it.
Rounds of ``steps`` env steps alternate between the two; ``reward_wrapper_vs_plain`` is the ratio of
their rates (1 = no overhead).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from benchmarks.builders import build_model, compose_config, env_dims, make_env, random_transitions
from benchmarks.ensemble_step import PAPER, SMOKE
from benchmarks.timing import interleaved, inverted, ratio, stats
from hx.core.config import build
from hx.sb3.reward_wrapper import IntrinsicRewardWrapper
from hx.sb3.sac_agent import SACSettings, make_sac


@dataclass(frozen=True)
class Sizes:
    overrides: list[str]
    warmup: int  # random steps before SB3's updates start (its learning_starts)
    steps: int  # env steps per timed round
    repeats: int


FULL = Sizes(PAPER, warmup=256, steps=20, repeats=5)
QUICK = Sizes(SMOKE, warmup=50, steps=20, repeats=2)


def run(*, quick: bool, device: torch.device) -> dict:
    """Time rounds of SB3 ``learn`` with and without the reward wrapper, alternately."""
    sizes = QUICK if quick else FULL
    cfg = compose_config(sizes.overrides)
    settings = SACSettings.create(cfg.sac)
    probe = make_env(cfg)
    model = build_model(cfg, *env_dims(probe), device)
    model.fit(*(t.to(device) for t in random_transitions(probe, 1024)))  # a fitted model's statistics
    probe.close()
    reward = build(cfg.reward)
    envs = {"plain": make_env(cfg),
            "wrapped": IntrinsicRewardWrapper(make_env(cfg), reward, model, settings.reward_scale)}
    agents = {}
    for name, env in envs.items():
        env.action_space.seed(0)
        agents[name] = make_sac(env, settings, device=device, learning_starts=sizes.warmup)
        agents[name].env.seed(0)
        agents[name].learn(total_timesteps=sizes.warmup)  # fill the buffer: updates start next
    fns = {name: (lambda a=a: a.learn(total_timesteps=sizes.steps, reset_num_timesteps=False))
           for name, a in agents.items()}
    rounds = interleaved(fns, repeats=sizes.repeats, device=device)
    for env in envs.values():
        env.close()
    rate = {name: inverted(stats(samples, "s"), sizes.steps, "steps/s") for name, samples in rounds.items()}
    return {
        "config": {"sac_batch_size": settings.batch_size, "sac_hidden_sizes": list(settings.hidden_sizes),
                   "ensemble_size": model.ensemble_size, "hidden_sizes": list(model.hidden_sizes),
                   "reward": cfg.reward.name, "steps_per_round": sizes.steps, "warmup": sizes.warmup},
        "plain_steps_per_s": rate["plain"],
        "wrapped_steps_per_s": rate["wrapped"],
        "reward_wrapper_vs_plain": ratio(rounds["plain"], rounds["wrapped"]),
    }

