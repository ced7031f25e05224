"""``python -m benchmarks.profile [NAME ...]``: where the time of a benchmarked step goes.

Runs a few paper-scale steps of each named subject under ``torch.profiler`` (CPU, and CUDA where
present) and prints the operators by self time: ``ensemble`` (a static-ensemble training step),
``generator`` (a generator sample + SVGD step), ``chain_generator`` (one refit of ``env=chain
method=ours`` as it ships: 10 function-space SVGD steps on the 80 inputs, on 300 chain transitions),
``imagination`` (one VecEnv step of 128 actors),
``wrapper`` (the reward wrapper's intrinsic reward of one transition). The numbers behind the
notes on the targets in docs/benchmarks.md; the profiler's own overhead inflates small operators.
"""
from __future__ import annotations

import argparse

import numpy as np
from torch.profiler import ProfilerActivity, profile

from benchmarks.builders import build_model, compose_config, env_dims, make_env, random_transitions
from benchmarks.ensemble_step import PAPER, fit_bench
from benchmarks.generator_probe import shipped_chain_generator
from benchmarks.generator_step import GENERATOR
from hx.core.config import build
from hx.core.utils import resolve_device
from hx.sb3.imagination_env import ImaginationVecEnv
from hx.sb3.reward_wrapper import IntrinsicRewardWrapper

STEPS = 4


def ensemble(device):
    return fit_bench(PAPER, 10_000, STEPS, device).fit


def generator(device):
    return fit_bench([*PAPER, *GENERATOR], 10_000, STEPS, device).fit


def _fitted(device):
    cfg = compose_config(PAPER)
    env = make_env(cfg)
    model = build_model(cfg, *env_dims(env), device)
    data = [t.to(device) for t in random_transitions(env, 1024)]
    return cfg, env, model, data


def chain_generator(device):
    model, data = shipped_chain_generator(device)
    return lambda: model.fit(*data)


def imagination(device):
    cfg, env, model, (obs, _act, _next_obs) = _fitted(device)
    n = int(cfg.scale.imagination.n_actors)
    venv = ImaginationVecEnv(env.observation_space, env.action_space, n_actors=n, horizon=10_000)
    venv.set_models(model.sample(), build(cfg.reward), obs)
    venv.reset()
    actions = np.zeros((n, env.action_space.shape[0]), np.float32)
    return lambda: [venv.step(actions) for _ in range(STEPS)]


def wrapper(device):
    cfg, env, model, (obs, act, next_obs) = _fitted(device)
    wrapped = IntrinsicRewardWrapper(env, build(cfg.reward), model)
    s, a, s2 = obs[0].numpy(), act[0].numpy(), next_obs[0].numpy()
    return lambda: [wrapped.intrinsic(s, a, s2) for _ in range(STEPS)]


SUBJECTS = {"ensemble": ensemble, "generator": generator, "chain_generator": chain_generator,
            "imagination": imagination, "wrapper": wrapper}
CALLS = {"chain_generator": "one refit (model.fit.steps SVGD steps)"}  # what one profiled call is; else STEPS steps


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.profile", description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"any of {', '.join(SUBJECTS)} (default: all)")
    parser.add_argument("--rows", type=int, default=15, help="operators listed per subject")
    parser.add_argument("--device", default="auto")
    args = parser.parse_args(argv)
    names = args.names or list(SUBJECTS)
    unknown = sorted(set(names) - set(SUBJECTS))
    if unknown:
        parser.error(f"unknown subjects {unknown}; choose from {list(SUBJECTS)}")
    device = resolve_device(args.device)
    activities = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if device.type == "cuda" else [])
    for name in names:
        fn = SUBJECTS[name](device)
        fn()  # warm up: optimizer state, allocations
        with profile(activities=activities) as prof:
            fn()
        print(f"== {name}: {CALLS.get(name, f'{STEPS} steps')}, operators by self time")
        print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=args.rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
