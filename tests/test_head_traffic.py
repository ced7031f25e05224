"""``benchmarks.head_traffic``: it counts every output head of the shipped chain generator, and its
floor is the sum of the passes it timed (docs/benchmarks.md, "Chain generator step")."""
from __future__ import annotations

import math

import pytest
import torch

from benchmarks import head_traffic
from benchmarks.generator_probe import shipped_chain_generator


@pytest.fixture(scope="module")
def measured():
    return head_traffic.measure(copies=2)


def test_the_counted_heads_are_those_of_the_chain_generator_as_shipped(measured):
    model, _ = shipped_chain_generator(torch.device("cpu"))
    width = model.generator_hidden[-1]
    # per target layer (in, out): a (width, in*out) weight head and a (width, out) bias head, with biases
    assert measured["chain_head_params"] == sum((width + 1) * (i * o + o) for i, o in model.shapes)
    hidden = sum(p.numel() for p in [*model.hidden_weights, *model.hidden_biases])
    assert measured["chain_head_params"] + hidden == sum(p.numel() for p in model.parameters())


def test_the_floor_is_the_sum_of_the_timed_passes(measured):
    assert set(measured["chain_step_ms"]) == {"forward h @ A", "backward dY @ A^T", "gradient h^T @ dY (fresh)",
                                              "fused AdamW"}
    assert all(v > 0 and math.isfinite(v) for v in measured["chain_step_ms"].values())
    assert math.isclose(measured["chain_step_floor_ms"], sum(measured["chain_step_ms"].values()), abs_tol=0.3)
