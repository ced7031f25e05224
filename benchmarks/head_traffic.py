"""``python -m benchmarks.head_traffic``: the memory-traffic floor of the chain generator's SVGD step.

One function-space step of ``env=chain method=ours`` touches the generators' output heads (per
target layer a (64, in*out) weight head and a (64, out) bias head, with their biases; 14.2M
parameters, 57 MB, in the shipped model) about ten times: the heads' forward reads them
(``h @ A``), the backward reads them again (``dY @ A^T``, for the hidden layers) and writes their
gradient (``h^T @ dY``), and fused AdamW reads weights, gradient and both moments and writes
weights and moments. The rest of the step (the generated 4 x 256 nets on 80 inputs, the kernel) is
small. This script builds the shipped model, times each of those passes on operands that are cold
(a rotation of ``--copies`` copies of its widest head, so none is still in cache) and fused AdamW
over the model's own heads, and scales the passes to all heads: the step's floor on this machine
with the supplement's architecture. Compare with ``python -m benchmarks.profile chain_generator``.
"""
from __future__ import annotations

import argparse
import json
import time

import torch

from benchmarks.generator_probe import shipped_chain_generator


def _cold_ms(fn, operands: list[torch.Tensor], rounds: int = 3) -> float:
    """Median over rounds of the mean time of ``fn(x)`` over operands too many to stay cached."""
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        for x in operands:
            fn(x)
        times.append((time.perf_counter() - start) / len(operands))
    return sorted(times)[len(times) // 2] * 1000


def head_parameters(model) -> list[torch.nn.Parameter]:
    """Every output-head parameter of a generator: weight and bias heads with their biases."""
    return [*model.head_weights, *model.head_biases, *model.bias_head_weights, *model.bias_head_biases]


def measure(copies: int = 24, timer=_cold_ms) -> dict:
    """The passes' times on one head (``timer(fn, operands)``, in ms: ``_cold_ms``), scaled to all heads."""
    model, _ = shipped_chain_generator(torch.device("cpu"))
    heads = head_parameters(model)
    total = sum(p.numel() for p in heads)
    widest = max(model.head_weights, key=lambda w: w.numel())  # (64, in*out) of a 256 x 256 layer
    hidden, columns = widest.shape
    operands = [torch.randn(hidden, columns) for _ in range(copies)]
    h, dy = torch.randn(model.ensemble_size, hidden), torch.randn(model.ensemble_size, columns)
    mb = widest.numel() * 4 / 1e6
    reference = timer(lambda a: a.sum(), operands)  # a plain read: the rate the GEMMs could reach
    passes = {
        "forward h @ A": timer(lambda a: torch.mm(h, a), operands),
        "backward dY @ A^T": timer(lambda a: torch.mm(dy, a.t()), operands),
        "gradient h^T @ dY (fresh)": timer(lambda a: torch.mm(h.t(), dy), operands),
    }
    for p in heads:
        p.grad = torch.randn_like(p)
    opt = torch.optim.AdamW(heads, lr=1e-3, weight_decay=1e-6, fused=True)
    opt.step()  # allocates the moments
    per_step = {k: v * total / widest.numel() for k, v in passes.items()}
    per_step["fused AdamW"] = timer(lambda _: opt.step(), [torch.empty(0)] * 5)
    return {
        "threads": torch.get_num_threads(), "head_mb": round(mb, 1), "chain_head_params": total,
        "read_ms": round(reference, 2), "read_gb_per_s": round(mb / reference, 1),
        "one_head_ms": {k: round(v, 2) for k, v in passes.items()},
        "one_head_gb_per_s": {k: round(mb / v, 1) for k, v in passes.items()},
        "chain_step_ms": {k: round(v, 1) for k, v in per_step.items()},
        "chain_step_floor_ms": round(sum(per_step.values()), 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.head_traffic", description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=24, help="cold heads rotated through (default 24, ~400 MB)")
    args = parser.parse_args(argv)
    print(json.dumps(measure(args.copies), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
