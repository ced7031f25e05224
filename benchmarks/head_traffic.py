"""``python -m benchmarks.head_traffic``: the memory-traffic floor of the chain generator's SVGD step.

One function-space step of ``env=chain method=ours`` touches the generators' output heads, 64 x
(in*out + out) weights and their biases per target layer, 14.2M parameters (57 MB) in all, about
ten times: the heads' forward
reads them (``h @ A``), the backward reads them again (``dY @ A^T``, for the hidden layers) and
writes their gradient (``h^T @ dY``), and fused AdamW reads weights, gradient and both moments and
writes weights and moments. The rest of the step (the 5 generated 4 x 256 nets on 80 inputs, the
kernel) is small. This script times each of those passes on operands that are cold (a rotation of
``--copies`` heads, so none is still in cache), at the chain's largest head shape (64 x 65536), and
fused AdamW over a chain-sized parameter set, and adds them up: the step's floor on this machine
with the supplement's architecture. Compare with ``python -m benchmarks.profile chain_generator``.
"""
from __future__ import annotations

import argparse
import json
import time

import torch

HIDDEN, COLUMNS, MODELS = 64, 65536, 5  # a 256 x 256 layer's head; ensemble_size 5
CHAIN_SHAPES = [(42, 256), (256, 256), (256, 256), (256, 256), (256, 40)]  # the chain model's layers (in, out)
# every head of the chain generator: per layer a (64, in*out) weight head and a (64, out) bias head, with biases
CHAIN_HEAD_PARAMS = sum((HIDDEN + 1) * (i * o + o) for i, o in CHAIN_SHAPES)


def _cold_ms(fn, operands: list[torch.Tensor], rounds: int = 3) -> float:
    """Median over rounds of the mean time of ``fn(x)`` over operands too many to stay cached."""
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        for x in operands:
            fn(x)
        times.append((time.perf_counter() - start) / len(operands))
    return sorted(times)[len(times) // 2] * 1000


def measure(copies: int = 24) -> dict:
    heads = [torch.randn(HIDDEN, COLUMNS) for _ in range(copies)]
    h, dy = torch.randn(MODELS, HIDDEN), torch.randn(MODELS, COLUMNS)
    mb = HIDDEN * COLUMNS * 4 / 1e6
    passes = {
        "read (sum)": _cold_ms(lambda a: a.sum(), heads),
        "forward h @ A": _cold_ms(lambda a: torch.mm(h, a), heads),
        "backward dY @ A^T": _cold_ms(lambda a: torch.mm(dy, a.t()), heads),
        "gradient h^T @ dY (fresh)": _cold_ms(lambda a: torch.mm(h.t(), dy), heads),
    }
    params = [torch.nn.Parameter(torch.randn(CHAIN_HEAD_PARAMS // 4)) for _ in range(4)]
    for p in params:
        p.grad = torch.randn_like(p)
    opt = torch.optim.AdamW(params, lr=1e-3, weight_decay=1e-6, fused=True)
    opt.step()
    adam = _cold_ms(lambda _: opt.step(), [torch.empty(0)] * 5)
    scale = CHAIN_HEAD_PARAMS / (HIDDEN * COLUMNS)  # all heads / one head
    per_step = {k: v * scale for k, v in passes.items() if k != "read (sum)"}
    per_step["fused AdamW"] = adam
    return {
        "threads": torch.get_num_threads(), "head_mb": round(mb, 1), "chain_head_params": CHAIN_HEAD_PARAMS,
        "one_head_ms": {k: round(v, 2) for k, v in passes.items()},
        "one_head_gb_per_s": {k: round(mb / v, 1) for k, v in passes.items() if "fresh" not in k},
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
