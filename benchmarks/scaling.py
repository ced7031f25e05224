"""``scaling``: the generator step and the variance reward vs ensemble size and batch size.

For every ensemble size E (models per step) and batch size B, ``method=ours``'s paper-scale
generator on HalfCheetah (:mod:`benchmarks.generator_step`, E and B changed by config overrides) is
timed on: one SVGD step (``fit`` of one step: sample E models, run them on a minibatch of B, SVGD,
AdamW), ``sample`` (E models, no gradient), ``predict`` of B (s, a) pairs by the E sampled models
followed by the variance reward (the path of imagination and of the reward wrapper), and the
variance reward alone on those (E, B, 17) predictions (:class:`~hx.rewards.variance.Variance`).
"""
from __future__ import annotations

from dataclasses import dataclass

import torch

from benchmarks.ensemble_step import PAPER, SMOKE, fit_bench
from benchmarks.generator_step import GENERATOR
from benchmarks.timing import interleaved, scaled, stats
from hx.rewards.variance import Variance

REWARD_CALLS = 20  # variance calls per timed sample: one takes microseconds to a millisecond


@dataclass(frozen=True)
class Sizes:
    overrides: list[str]
    ensemble_sizes: tuple[int, ...]
    batch_sizes: tuple[int, ...]
    rows: int
    repeats: int


FULL = Sizes(PAPER, ensemble_sizes=(8, 16, 32, 64), batch_sizes=(256, 1024), rows=10_000, repeats=3)
QUICK = Sizes(SMOKE, ensemble_sizes=(2, 4), batch_sizes=(16, 32), rows=256, repeats=2)


def measure(overrides: list[str], e: int, b: int, rows: int, repeats: int, device: torch.device) -> dict:
    """One row of the table: E models, batch B."""
    bench = fit_bench([*overrides, *GENERATOR, f"model.ensemble_size={e}", f"model.fit.batch_size={b}"],
                      rows, 1, device)
    model = bench.model
    obs, act = (torch.randn(b, d, device=device) for d in (model.obs_dim, model.act_dim))
    models = model.sample(e)
    reward = Variance()
    pred = models.predict(obs, act)

    def rewards() -> None:
        for _ in range(REWARD_CALLS):
            reward(pred)

    rounds = interleaved({"step": bench.fit, "sample": lambda: model.sample(e),
                          "predict_reward": lambda: reward(models.predict(obs, act)),
                          "reward": rewards}, repeats=repeats, device=device)
    ms = {name: scaled(stats(samples, "s"), 1e3, "ms") for name, samples in rounds.items()}
    return {"ensemble_size": e, "batch_size": b, "generator_step_ms": ms["step"], "sample_ms": ms["sample"],
            "predict_reward_ms": ms["predict_reward"],
            "variance_reward_ms": scaled(ms["reward"], 1.0 / REWARD_CALLS, "ms")}


def run(*, quick: bool, device: torch.device) -> dict:
    """The table, one row per (E, B)."""
    sizes = QUICK if quick else FULL
    rows = [measure(sizes.overrides, e, b, sizes.rows, sizes.repeats, device)
            for e in sizes.ensemble_sizes for b in sizes.batch_sizes]
    return {"ensemble_sizes": list(sizes.ensemble_sizes), "batch_sizes": list(sizes.batch_sizes), "rows": rows}
