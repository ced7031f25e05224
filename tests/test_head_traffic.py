"""``benchmarks.head_traffic``: its parameter count is the shipped chain generator's, and its floor
is the sum of the passes it timed (docs/benchmarks.md, "Chain generator step")."""
from __future__ import annotations

import math

import torch

from benchmarks import head_traffic
from benchmarks.builders import build_model, compose_config


def test_the_counted_heads_are_those_of_the_chain_generator_as_shipped():
    cfg = compose_config(["env=chain", "method=ours"])
    model = build_model(cfg, int(cfg.env.n_states), 2, torch.device("cpu"))
    heads = [*model.head_weights, *model.head_biases, *model.bias_head_weights, *model.bias_head_biases]
    assert sum(p.numel() for p in heads) == head_traffic.CHAIN_HEAD_PARAMS


def test_the_floor_is_the_sum_of_the_timed_passes():
    out = head_traffic.measure(copies=2)
    assert set(out["chain_step_ms"]) == {"forward h @ A", "backward dY @ A^T", "gradient h^T @ dY (fresh)",
                                         "fused AdamW"}
    assert all(v > 0 and math.isfinite(v) for v in out["chain_step_ms"].values())
    assert math.isclose(out["chain_step_floor_ms"], sum(out["chain_step_ms"].values()), abs_tol=0.3)
