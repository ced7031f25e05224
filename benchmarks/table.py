"""The targets of issues 7 and 34 and the printed table of a results dict."""
from __future__ import annotations

from collections.abc import Sequence

# name: (path in the results, comparison, bound) - the targets for a full run on a 2-core CPU.
TARGETS: dict[str, tuple[tuple[str, ...], str, float]] = {
    "ensemble_vs_gemm_floor": (("ensemble_step", "ensemble_vs_gemm_floor"), "<=", 1.4),
    "generator_vs_ensemble": (("generator_step", "generator_vs_ensemble"), "<=", 2.0),
    "chain_run_s": (("mcts_step", "chain_run", "wall_s"), "<=", 180.0),
    "reward_wrapper_vs_plain": (("sac_wrapper_overhead", "reward_wrapper_vs_plain"), ">=", 0.9),
    "ours_vs_disagreement_to_full": (("chain_explore", "ours_vs_disagreement_to_full"), "<=", 3.0),
    "update_vs_gemm_floor": (("sac_update", "update_vs_gemm_floor"), "<=", 1.3),  # issue 34
    "startup_refusal_s": (("startup", "refusal_s"), "<=", 1.5),  # issue 34, on the idle machine
    "startup_class_refusal_s": (("startup", "class_refusal_s"), "<=", 1.5),  # issue 34: the options' contracts
}

# (label, path in the results) of the main table's rows.
ROWS: list[tuple[str, tuple[str, ...]]] = [
    ("ensemble step", ("ensemble_step", "step_ms")),
    ("  its GEMM floor", ("ensemble_step", "gemm_floor_ms")),
    ("  ensemble_vs_gemm_floor", ("ensemble_step", "ensemble_vs_gemm_floor")),
    ("  ensemble_vs_square_gemm", ("ensemble_step", "ensemble_vs_square_gemm")),
    ("  achieved", ("ensemble_step", "achieved_gflops")),
    ("  GEMMs alone", ("ensemble_step", "gemm_gflops")),
    ("  square GEMM", ("ensemble_step", "square_gemm_gflops")),
    ("generator step", ("generator_step", "step_ms")),
    ("  ensemble step (same rounds)", ("generator_step", "ensemble_step_ms")),
    ("  generator sample (32 models)", ("generator_step", "sample_ms")),
    ("  generator_vs_ensemble", ("generator_step", "generator_vs_ensemble")),
    ("imagination", ("imagination", "transitions_per_s")),
    ("  VecEnv step", ("imagination", "step_ms")),
    ("  its GEMM floor", ("imagination", "gemm_floor_step_ms")),
    ("  imagination_vs_gemm_floor", ("imagination", "imagination_vs_gemm_floor")),
    ("SAC, plain", ("sac_wrapper_overhead", "plain_steps_per_s")),
    ("SAC, reward wrapper", ("sac_wrapper_overhead", "wrapped_steps_per_s")),
    ("  reward_wrapper_vs_plain", ("sac_wrapper_overhead", "reward_wrapper_vs_plain")),
    ("SAC update (hx: batched, fused)", ("sac_update", "fused_updates_per_s")),
    ("  SB3's separate critics", ("sac_update", "separate_updates_per_s")),
    ("  default Adam (a loop per tensor)", ("sac_update", "loop_updates_per_s")),
    ("  foreach Adam", ("sac_update", "foreach_updates_per_s")),
    ("  GEMM floor, separate products", ("sac_update", "gemm_floor_updates_per_s")),
    ("  GEMM floor, batched products", ("sac_update", "batched_gemm_floor_updates_per_s")),
    ("  achieved", ("sac_update", "achieved_gflops")),
    ("  separate products alone", ("sac_update", "gemm_gflops")),
    ("  batched products alone", ("sac_update", "batched_gemm_gflops")),
    ("  fused_vs_loop", ("sac_update", "fused_vs_loop")),
    ("  batched_vs_separate", ("sac_update", "batched_vs_separate")),
    ("  update_vs_gemm_floor", ("sac_update", "update_vs_gemm_floor")),
    ("  update_vs_batched_floor", ("sac_update", "update_vs_batched_floor")),
    ("  separate_vs_gemm_floor", ("sac_update", "separate_vs_gemm_floor")),
    ("chain action, 25 x 10 rollouts", ("mcts_step", "action_ms")),
    ("chain action, policy=mcts", ("mcts_step", "default_action_ms")),
    ("  tabulate the models", ("mcts_step", "tabulate_ms")),
    ("  one refit (10 steps)", ("mcts_step", "refit_ms")),
    ("chain to full coverage, ours", ("chain_explore", "ours_wall_s")),
    ("  disagreement (same rounds)", ("chain_explore", "disagreement_wall_s")),
    ("  ours_vs_disagreement_to_full", ("chain_explore", "ours_vs_disagreement_to_full")),
    ("startup: python -c pass", ("startup", "bare_s")),
    ("  hx-run refusal (seed=abc)", ("startup", "refusal_s")),
    ("  its CPU time", ("startup", "refusal_cpu_s")),
    ("  refusal_vs_bare", ("startup", "refusal_vs_bare")),
    ("  class refusal (method=icm)", ("startup", "class_refusal_s")),
    ("  its CPU time", ("startup", "class_refusal_cpu_s")),
    ("  smoke run, first progress line", ("startup", "first_progress_s")),
    ("  its CPU time", ("startup", "first_progress_cpu_s")),
    ("  first_progress_vs_bare", ("startup", "first_progress_vs_bare")),
]


def lookup(results: dict, path: Sequence[str]):
    """``results[path[0]][path[1]]...``, or None where a part is missing."""
    node = results
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def median(value) -> float | None:
    """A number, or the median of a statistics dict."""
    if isinstance(value, dict):
        return value.get("median")
    return value if isinstance(value, (int, float)) else None


def check_targets(results: dict) -> dict:
    """``{name: {"value", "target", "met"}}`` for every target whose figure was measured."""
    out = {}
    for name, (path, op, bound) in TARGETS.items():
        value = median(lookup(results, path))
        if value is not None:
            met = value <= bound if op == "<=" else value >= bound
            out[name] = {"value": value, "target": f"{op} {bound:g}", "met": bool(met)}
    return out


def _fmt(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"


def _cell(s) -> tuple[str, str, str]:
    if isinstance(s, dict):
        return _fmt(s["median"]), f"[{_fmt(s['min'])}, {_fmt(s['max'])}] n={s['n']}", s["unit"]
    return _fmt(s), "", ""


def format_table(results: dict) -> str:
    """The main figures (median, [min, max]), the targets and the scaling table, as text."""
    lines = [f"{'figure':34} {'median':>9}  {'[min, max]':26} unit"]
    for label, path in ROWS:
        value = lookup(results, path)
        if value is not None:
            med, spread, unit = _cell(value)
            lines.append(f"{label:34} {med:>9}  {spread:26} {unit}")
    chain = lookup(results, ("mcts_step", "chain_run"))
    if chain:
        note = ", timed out" if chain.get("timed_out") else ""
        lines.append(f"{'chain run, ' + str(chain['episodes']) + ' episodes':34} {_fmt(chain['wall_s']):>9}  "
                     f"{'n=1':26} s ({_fmt(chain['env_steps_per_s'])} env steps/s{note})")
    targets = results.get("targets", {})
    if targets:
        lines += ["", f"{'target':26} {'value':>9}  {'bound':10} met"]
        lines += [f"{name:26} {_fmt(t['value']):>9}  {t['target']:10} {'yes' if t['met'] else 'NO'}"
                  for name, t in targets.items()]
    scaling = results.get("scaling")
    if scaling:
        lines += ["", f"{'E':>4} {'B':>5} {'generator step ms':>18} {'sample ms':>10} "
                      f"{'predict+variance ms':>20} {'variance ms':>12}"]
        for row in scaling["rows"]:
            lines.append(f"{row['ensemble_size']:>4} {row['batch_size']:>5} "
                         f"{_fmt(row['generator_step_ms']['median']):>18} {_fmt(row['sample_ms']['median']):>10} "
                         f"{_fmt(row['predict_reward_ms']['median']):>20} "
                         f"{_fmt(row['variance_reward_ms']['median']):>12}")
    return "\n".join(lines)
