"""``benchmarks.head_traffic``: it counts every output head of the shipped chain generator, scales the
passes it timed on the widest head to all heads (fused AdamW, timed over all heads, is not scaled), and
its floor is their sum (docs/benchmarks.md, "Chain generator step"). The timer is replaced by one that
returns set times, so the arithmetic is checked and nothing here depends on this machine's speed."""
from __future__ import annotations

import pytest
import torch

from benchmarks import head_traffic
from benchmarks.generator_probe import shipped_chain_generator

# What the fake timer answers, in the order measure() times: the plain read, the three GEMMs, AdamW.
SET_MS = {"read": 0.5, "forward h @ A": 1.0, "backward dY @ A^T": 2.0, "gradient h^T @ dY (fresh)": 4.0,
          "fused AdamW": 3.0}


@pytest.fixture(scope="module")
def timed():
    """measure() with a timer that runs each pass once on every operand and returns SET_MS in order."""
    answers, ran = iter(SET_MS.values()), []

    def timer(fn, operands):
        for x in operands:
            fn(x)
        ran.append(len(operands))
        return next(answers)

    return head_traffic.measure(copies=2, timer=timer), ran


@pytest.fixture(scope="module")
def shipped():
    """The shipped chain generator, built once for the tests that read its heads (none changes it)."""
    model, _ = shipped_chain_generator(torch.device("cpu"))
    return model


def _widest_head(model) -> int:
    return max(w.numel() for w in model.head_weights)


def test_the_counted_heads_are_those_of_the_chain_generator_as_shipped(timed, shipped):
    measured, _ = timed
    model = shipped
    width = model.generator_hidden[-1]
    # per target layer (in, out): a (width, in*out) weight head and a (width, out) bias head, with biases
    assert measured["chain_head_params"] == sum((width + 1) * (i * o + o) for i, o in model.shapes)
    hidden = sum(p.numel() for p in [*model.hidden_weights, *model.hidden_biases])
    assert measured["chain_head_params"] + hidden == sum(p.numel() for p in model.parameters())


def test_every_pass_is_timed_once_on_its_operands(timed):
    _, ran = timed
    assert ran == [2, 2, 2, 2, 5]  # the read and the GEMMs on the 2 cold copies, AdamW's 5 steps


def test_the_gemm_passes_are_scaled_to_all_heads_and_adamw_is_not(timed, shipped):
    measured, _ = timed
    heads = measured["chain_head_params"] / _widest_head(shipped)  # ~3.4 widest heads' worth of parameters
    gemms = [k for k in SET_MS if k not in ("read", "fused AdamW")]
    assert measured["one_head_ms"] == {k: SET_MS[k] for k in gemms}
    assert measured["chain_step_ms"] == {**{k: round(SET_MS[k] * heads, 1) for k in gemms},
                                         "fused AdamW": SET_MS["fused AdamW"]}
    assert measured["read_ms"] == SET_MS["read"]
    assert measured["read_gb_per_s"] == round(measured["head_mb"] / SET_MS["read"], 1)


def test_the_floor_is_the_sum_of_the_scaled_passes(timed, shipped):
    measured, _ = timed
    heads = measured["chain_head_params"] / _widest_head(shipped)
    expected = sum(SET_MS[k] for k in ("forward h @ A", "backward dY @ A^T", "gradient h^T @ dY (fresh)")) * heads
    assert measured["chain_step_floor_ms"] == round(expected + SET_MS["fused AdamW"], 1)


def test_the_cold_timer_reports_the_mean_per_operand_in_milliseconds(monkeypatch):
    """On a clock that each call of fn moves on by its operand's seconds, every round reads 2 ms."""
    clock, calls = [0.0], []
    monkeypatch.setattr(head_traffic, "time", type("Clock", (), {"perf_counter": staticmethod(lambda: clock[0])}))

    def fn(seconds):
        calls.append(seconds)
        clock[0] += seconds

    assert head_traffic._cold_ms(fn, [0.001, 0.003], rounds=3) == pytest.approx(2.0)
    assert calls == [0.001, 0.003] * 3
