"""``generator_step``: sampling 32 models from the paper's generator and one amortized-SVGD step.

``method=ours``'s generator on HalfCheetah as the config tree builds it (per-layer generators
z=32 -> 64 -> 64 -> the weights of a 4 x 512 ReLU target net; m=32 models per step on one shared
minibatch of 256), trained through its real ``fit``: each step generates 32 fresh models, runs them
on the minibatch, computes the SVGD direction and steps AdamW over the generator. Reference, in
alternating rounds: the paper-scale static-ensemble step of :mod:`benchmarks.ensemble_step`
(``generator_vs_ensemble``). Also timed: ``sample`` alone (32 models, no gradient).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from benchmarks.ensemble_step import PAPER, SMOKE, config_of, fit_bench
from benchmarks.timing import interleaved, ratio, scaled, stats

GENERATOR = ["method=ours"]  # model=generator, reward=variance


@dataclass(frozen=True)
class Sizes:
    overrides: list[str]
    rows: int
    steps_per_fit: int
    repeats: int


FULL = Sizes(PAPER, rows=10_000, steps_per_fit=2, repeats=7)
QUICK = Sizes(SMOKE, rows=512, steps_per_fit=2, repeats=3)


def parameter_count(model: torch.nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def run(*, quick: bool, device: torch.device) -> dict:
    """Time generator steps, ensemble steps and generator samples in alternating rounds."""
    sizes = QUICK if quick else FULL
    generator = fit_bench([*sizes.overrides, *GENERATOR], sizes.rows, sizes.steps_per_fit, device)
    ensemble = fit_bench(sizes.overrides, sizes.rows, sizes.steps_per_fit, device)
    rounds = interleaved({"ensemble": ensemble.fit, "generator": generator.fit,
                          "sample": generator.model.sample}, repeats=sizes.repeats, device=device)
    gen = [t / generator.steps for t in rounds["generator"]]
    ens = [t / ensemble.steps for t in rounds["ensemble"]]
    model = generator.model
    return {
        "config": {**config_of(model), "z_dim": model.z_dim, "generator_hidden": list(model.generator_hidden),
                   "parameters": parameter_count(model),
                   "ensemble_parameters": parameter_count(ensemble.model)},
        "step_ms": scaled(stats(gen, "s"), 1e3, "ms"),
        "ensemble_step_ms": scaled(stats(ens, "s"), 1e3, "ms"),
        "sample_ms": scaled(stats(rounds["sample"], "s"), 1e3, "ms"),
        "generator_vs_ensemble": ratio(gen, ens),
    }
