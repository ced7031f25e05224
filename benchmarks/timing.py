"""Repeated timing: medians with their spread, and interleaved rounds for ratios.

On a shared 2-core CPU the load drifts while a benchmark runs, so a figure and its reference are
measured in alternating rounds (reference, subject, reference, subject, ...) and every ratio is
the median of the per-round ratios: both sides of a ratio see about the same load.
"""
from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Mapping

import torch


def synchronize(device: torch.device | str | None) -> None:
    """Wait for queued device work (CUDA kernels run asynchronously); a no-op on the CPU."""
    if device is not None and torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def stats(samples: list[float], unit: str) -> dict:
    """Median, min, max, quartiles and count of ``samples`` (at least one), tagged with ``unit``."""
    if not samples:
        raise ValueError("stats of no samples")
    values = sorted(float(s) for s in samples)
    if len(values) >= 2:
        q1, _, q3 = statistics.quantiles(values, n=4, method="inclusive")
    else:
        q1 = q3 = values[0]
    return {"median": statistics.median(values), "min": values[0], "max": values[-1],
            "q1": q1, "q3": q3, "n": len(values), "unit": unit}


def scaled(s: dict, factor: float, unit: str) -> dict:
    """The statistics ``s`` times a positive ``factor`` (order is kept), in a new ``unit``."""
    out = {k: s[k] * factor for k in ("median", "min", "max", "q1", "q3")}
    return {**out, "n": s["n"], "unit": unit}


def inverted(s: dict, factor: float, unit: str) -> dict:
    """``factor / x`` of the statistics ``s`` (a time into a rate): min and max swap, so do q1, q3."""
    return {"median": factor / s["median"], "min": factor / s["max"], "max": factor / s["min"],
            "q1": factor / s["q3"], "q3": factor / s["q1"], "n": s["n"], "unit": unit}


def time_once(fn: Callable[[], object], device: torch.device | str | None = None) -> float:
    """Seconds of one call of ``fn``, device work included."""
    synchronize(device)
    start = time.perf_counter()
    fn()
    synchronize(device)
    return time.perf_counter() - start


def interleaved(fns: Mapping[str, Callable[[], object]], *, repeats: int, warmup: int = 1,
                device: torch.device | str | None = None) -> dict[str, list[float]]:
    """Time every function of ``fns`` once per round, for ``warmup`` untimed then ``repeats`` rounds.

    Returns:
        ``{name: [seconds of round 1, ..., round repeats]}``: entry i of every list was measured in
        the same round, next to the others.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    for _ in range(warmup):
        for fn in fns.values():
            fn()
    samples: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            samples[name].append(time_once(fn, device))
    return samples


def repeated(fn: Callable[[], object], *, repeats: int, warmup: int = 1,
             device: torch.device | str | None = None) -> list[float]:
    """Seconds of ``repeats`` timed calls of ``fn`` after ``warmup`` untimed ones."""
    return interleaved({"fn": fn}, repeats=repeats, warmup=warmup, device=device)["fn"]


def ratio(numerator: list[float], denominator: list[float]) -> dict:
    """Statistics of the per-round ratios ``numerator[i] / denominator[i]`` (unit ``x``)."""
    if len(numerator) != len(denominator):
        raise ValueError(f"ratio of {len(numerator)} and {len(denominator)} rounds")
    return stats([a / b for a, b in zip(numerator, denominator, strict=True)], "x")
