"""The benchmark suite runs: ``python -m benchmarks.run --quick`` writes a well-formed results JSON.

Benchmarks are not tests: nothing here asserts a timing, only that every figure is there, is a
positive finite number and that its statistics are ordered.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest
from forked_cli import run_module

REPO = Path(__file__).resolve().parents[1]
SECTIONS = {
    "ensemble_step": ["step_ms", "gemm_floor_ms", "ensemble_vs_gemm_floor", "ensemble_vs_square_gemm",
                      "achieved_gflops", "gemm_gflops", "square_gemm_gflops", "gflop_per_step"],
    "generator_step": ["step_ms", "ensemble_step_ms", "sample_ms", "generator_vs_ensemble"],
    "mcts_step": ["action_ms", "default_action_ms", "tabulate_ms", "refit_ms", "chain_run"],
    "imagination": ["transitions_per_s", "step_ms", "gemm_floor_step_ms", "imagination_vs_gemm_floor"],
    "sac_wrapper_overhead": ["plain_steps_per_s", "wrapped_steps_per_s", "reward_wrapper_vs_plain"],
    "sac_update": ["loop_updates_per_s", "foreach_updates_per_s", "fused_updates_per_s", "gemm_floor_updates_per_s",
                   "separate_updates_per_s", "batched_gemm_floor_updates_per_s", "achieved_gflops", "gemm_gflops",
                   "batched_gemm_gflops", "fused_vs_loop", "batched_vs_separate", "update_vs_gemm_floor",
                   "update_vs_batched_floor", "separate_vs_gemm_floor"],
    "chain_explore": ["runs", "ours_wall_s", "disagreement_wall_s", "ours_vs_disagreement_to_full"],
    "scaling": ["ensemble_sizes", "batch_sizes", "rows"],
    "startup": ["bare_s", "refusal_s", "class_refusal_s", "first_progress_s", "refusal_cpu_s", "refusal_vs_bare",
                "first_progress_vs_bare", "commands"],
}
TARGETS = ["ensemble_vs_gemm_floor", "generator_vs_ensemble", "chain_run_s", "reward_wrapper_vs_plain",
           "ours_vs_disagreement_to_full", "update_vs_gemm_floor", "startup_refusal_s", "startup_class_refusal_s"]
STAT_KEYS = {"median", "min", "max", "q1", "q3", "n", "unit"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """(results dict, stdout) of one quick run into a temporary file: ``python -m benchmarks.run`` in a
    process of its own forked off the tests' server (tests/forked_cli.py), which imported torch and
    MLflow once; every command the benchmarks time is still a fresh ``python -m hx.cli``."""
    out = tmp_path_factory.mktemp("bench") / "results.json"
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1"}
    proc = run_module("benchmarks.run", ["--quick", "--out", str(out)], cwd=REPO, env=env, timeout=600)
    assert proc.returncode == 0, f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return json.loads(out.read_text()), proc.stdout


def numbers(node, path=""):
    """Every (path, number) in a JSON tree, booleans excluded."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from numbers(v, f"{path}.{k}")
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from numbers(v, f"{path}[{i}]")
    elif isinstance(node, (int, float)) and not isinstance(node, bool):
        yield path, node


def stat_dicts(node):
    """Every statistics dict (median, min, max, ...) in a JSON tree."""
    if isinstance(node, dict):
        if STAT_KEYS <= set(node):
            yield node
        for v in node.values():
            yield from stat_dicts(v)
    elif isinstance(node, list):
        for v in node:
            yield from stat_dicts(v)


def test_every_section_and_figure_is_there(quick):
    results, _ = quick
    assert results["mode"] == "quick"
    for section, keys in SECTIONS.items():
        assert section in results, section
        missing = [k for k in keys if k not in results[section]]
        assert not missing, f"{section} lacks {missing}"
    chain = results["mcts_step"]["chain_run"]
    assert {"wall_s", "episodes", "env_steps", "env_steps_per_s", "command"} <= set(chain)


def test_the_startup_section_times_each_command_once_beside_the_bare_interpreter(quick):
    """benchmarks/startup.py's figures as the suite writes them (its own tests: tests/test_bench_startup.py)."""
    results, stdout = quick
    section = results["startup"]
    commands = ["bare", "refusal", "class_refusal", "first_progress"]
    for name in [*(f"{c}_s" for c in commands), *(f"{c}_cpu_s" for c in commands),
                 *(f"{c}_vs_bare" for c in commands[1:])]:
        s = section[name]
        assert s["unit"] == ("x" if name.endswith("_vs_bare") else "s") and s["n"] == 1, name
    assert section["refusal_s"]["median"] > section["bare_s"]["median"]  # hx-run does more than python -c pass
    assert section["commands"]["refusal"] == "hx-run env=chain scale=smoke method=ours seed=abc"
    assert "hx-run refusal (seed=abc)" in stdout and "startup_refusal_s" in stdout  # the printed table


def test_every_measured_number_is_positive_and_finite(quick):
    results, _ = quick
    found = 0
    for section in SECTIONS:
        for path, value in numbers(results[section], section):
            assert math.isfinite(value) and value > 0, f"{path} = {value}"
            found += 1
    assert found > 50
    assert results["total_s"] > 0


def test_statistics_are_ordered_and_ratios_unitless(quick):
    results, _ = quick
    stats = list(stat_dicts({k: results[k] for k in SECTIONS}))
    assert len(stats) > 20
    for s in stats:
        assert s["min"] <= s["q1"] <= s["median"] <= s["q3"] <= s["max"], s
        assert isinstance(s["n"], int) and s["n"] >= 1
    for section, key in [("ensemble_step", "ensemble_vs_gemm_floor"), ("generator_step", "generator_vs_ensemble"),
                         ("imagination", "imagination_vs_gemm_floor"),
                         ("sac_wrapper_overhead", "reward_wrapper_vs_plain")]:
        assert results[section][key]["unit"] == "x"


def test_scaling_table_has_a_row_per_size_pair(quick):
    scaling = quick[0]["scaling"]
    pairs = {(r["ensemble_size"], r["batch_size"]) for r in scaling["rows"]}
    assert pairs == {(e, b) for e in scaling["ensemble_sizes"] for b in scaling["batch_sizes"]}
    for row in scaling["rows"]:
        assert {"generator_step_ms", "sample_ms", "predict_reward_ms", "variance_reward_ms"} <= set(row)


def test_machine_info_and_targets(quick):
    results, stdout = quick
    machine = results["machine"]
    assert machine["cpu"] and machine["cpu_count"] >= 1 and machine["torch_threads"] >= 1
    assert machine["torch"] and machine["device"]
    assert set(results["targets"]) == set(TARGETS)
    for name, t in results["targets"].items():
        assert isinstance(t["met"], bool) and math.isfinite(t["value"]) and t["target"][:2] in ("<=", ">=")
        assert name in stdout  # the printed table lists every target


def test_the_sac_update_floor_counts_the_updates_matmuls():
    from benchmarks.gemm import flops
    from benchmarks.sac_update import Sizes, batched_update_gemms, update_gemms

    s = Sizes(obs_dim=4, act_dim=2, hidden=8, batch=10, updates=1, repeats=1)
    actor_fwd = 2 * 10 * (4 * 8 + 8 * 8 + 8 * 4)          # per pass over the batch
    critic_fwd = 2 * 2 * 10 * (6 * 8 + 8 * 8 + 8 * 1)      # both critics
    actor_bwd = 2 * 10 * (4 * 8 + 8 * 8 + 8 * 4) + 2 * 10 * (8 * 8 + 8 * 4)  # dW at every layer, dX past the first
    critic_bwd = 2 * 2 * 10 * (6 * 8 + 8 * 8 + 8 * 1) + 2 * 2 * 10 * (8 * 8 + 8 * 1)
    to_actions = 2 * 2 * 10 * 8 * 6                       # dX of the first critic layer, down to the actions
    expected = (actor_fwd + actor_bwd) + actor_fwd + critic_fwd + (critic_fwd + critic_bwd) * 2 + to_actions
    assert flops(update_gemms(s)) == expected
    # the batched critics compute the same products but no critic weight gradient in the actor's loss,
    # and there the gradient of the first layer's input for the 2 action columns only, not all 6
    critic_dw = 2 * 2 * 10 * (6 * 8 + 8 * 8 + 8 * 1)
    state_columns = 2 * 2 * 10 * 8 * 4
    assert flops(batched_update_gemms(s)) == expected - critic_dw - state_columns
    assert {g.batch for g in batched_update_gemms(s)} == {1, 2} and {g.batch for g in update_gemms(s)} == {1}
