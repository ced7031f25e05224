"""``ensemble_step``: one training step of the paper-scale static ensemble vs its GEMM floor.

The model is ``method=disagreement``'s ensemble on HalfCheetah as the config tree builds it
(E=32 members of 4 x 512 ReLU, batch 256 per member, AdamW; obs 17, act 6), trained through its
real ``fit``: a step is one forward, backward and optimizer step of all members (``train_step``),
timed as a ``fit`` of k steps divided by k. The reference, measured in alternating rounds with the
step, is the step's GEMMs run alone by ``torch.matmul`` (:mod:`benchmarks.gemm`); a square GEMM
gives the machine's best-case rate for context.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from benchmarks.builders import build_model, compose_config, env_dims, fit_steps, make_env, random_transitions
from benchmarks.gemm import GemmRunner, flops, square_runner, train_gemms
from benchmarks.timing import interleaved, inverted, ratio, scaled, stats

PAPER = ["env=halfcheetah", "experiment=explore", "method=disagreement"]  # scale=paper: the default
SMOKE = [*PAPER, "scale=smoke"]


@dataclass(frozen=True)
class Sizes:
    overrides: list[str]
    rows: int  # transitions in the buffer the model is fit on
    steps_per_fit: int
    repeats: int
    square: int  # n of the square reference GEMM


FULL = Sizes(PAPER, rows=10_000, steps_per_fit=2, repeats=9, square=2048)
QUICK = Sizes(SMOKE, rows=512, steps_per_fit=2, repeats=3, square=256)


@dataclass
class FitBench:
    """A model ready to be timed: ``fit()`` runs ``steps`` training steps on fixed data."""

    model: torch.nn.Module
    fit: Callable[[], object]
    steps: int


def fit_bench(overrides: list[str], rows: int, steps: int, device: torch.device) -> FitBench:
    """The model of ``overrides`` with a buffer of ``rows`` random HalfCheetah-shaped transitions."""
    cfg = compose_config([*overrides, *fit_steps(steps)])
    env = make_env(cfg)
    model = build_model(cfg, *env_dims(env), device)
    data = [t.to(device) for t in random_transitions(env, rows)]
    env.close()
    return FitBench(model, lambda: model.fit(*data), steps)


def config_of(model) -> dict:
    """The sizes that define a model's step."""
    return {"class": type(model).__name__, "ensemble_size": model.ensemble_size,
            "hidden_sizes": list(model.hidden_sizes), "activation": model.activation,
            "obs_dim": model.obs_dim, "act_dim": model.act_dim, "batch_size": model.schedule.batch_size}


def run(*, quick: bool, device: torch.device) -> dict:
    """Time the step, its GEMM floor and a square GEMM in alternating rounds."""
    sizes = QUICK if quick else FULL
    bench = fit_bench(sizes.overrides, sizes.rows, sizes.steps_per_fit, device)
    model = bench.model
    gemms = train_gemms(model.ensemble_size, model.schedule.batch_size, model.shapes)
    floor, square = GemmRunner(gemms, device), square_runner(sizes.square, device)
    rounds = interleaved({"floor": floor.run, "step": bench.fit, "square": square.run},
                         repeats=sizes.repeats, device=device)
    step = [t / bench.steps for t in rounds["step"]]  # seconds per training step
    step_flops = flops(gemms)
    square_floor = [t * step_flops / square.flops for t in rounds["square"]]  # the step at the square rate
    step_ms = scaled(stats(step, "s"), 1e3, "ms")
    return {
        "config": {**config_of(model), "rows": sizes.rows, "steps_per_fit": bench.steps},
        "gflop_per_step": step_flops / 1e9,
        "step_ms": step_ms,
        "gemm_floor_ms": scaled(stats(rounds["floor"], "s"), 1e3, "ms"),
        "achieved_gflops": inverted(stats(step, "s"), step_flops / 1e9, "GFLOP/s"),
        "gemm_gflops": inverted(stats(rounds["floor"], "s"), step_flops / 1e9, "GFLOP/s"),
        "square_gemm_gflops": inverted(stats(rounds["square"], "s"), square.flops / 1e9, "GFLOP/s"),
        "ensemble_vs_gemm_floor": ratio(step, rounds["floor"]),
        "ensemble_vs_square_gemm": ratio(step, square_floor),
    }
