"""``python -m benchmarks.run [--quick] [--out PATH]``: every benchmark in one process.

Writes the results as JSON (default ``benchmarks/results.json``) and prints a table. ``--quick``
runs each benchmark at smoke sizes in seconds (for tests: the figures mean nothing then).
"""
from __future__ import annotations

import argparse
import gc
import json
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from benchmarks import (
    chain_explore,
    chain_run,
    ensemble_step,
    generator_step,
    imagination,
    mcts_step,
    sac_update,
    sac_wrapper,
    scaling,
    startup,
)
from benchmarks.machine import load_average, machine_info
from benchmarks.table import check_targets, format_table
from hx.core.utils import resolve_device, seed_everything

# Result key -> benchmark, in the order they run. chain_run's result goes inside mcts_step's.
BENCHMARKS = {
    "ensemble_step": ensemble_step.run,
    "generator_step": generator_step.run,
    "imagination": imagination.run,
    "sac_wrapper_overhead": sac_wrapper.run,
    "sac_update": sac_update.run,
    "mcts_step": mcts_step.run,
    "chain_run": chain_run.run,
    "chain_explore": chain_explore.run,
    "scaling": scaling.run,
    "startup": startup.run,
}
DEFAULT_OUT = Path(__file__).resolve().parent / "results.json"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.run", description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="tiny sizes, seconds: checks that it runs")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help=f"JSON file to write ({DEFAULT_OUT})")
    parser.add_argument("--only", default=None,
                        help=f"comma-separated subset of {','.join(BENCHMARKS)} (default: all)")
    parser.add_argument("--device", default="auto", help="cpu, cuda, auto (CUDA when present)")
    args = parser.parse_args(argv)
    names = list(BENCHMARKS) if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    unknown = sorted(set(names) - set(BENCHMARKS))
    if unknown:
        parser.error(f"--only: unknown benchmarks {unknown}; choose from {list(BENCHMARKS)}")
    args.names = names
    return args


def run_all(names: list[str], *, quick: bool, device) -> dict:
    """Run the named benchmarks in order; the results dict with machine info, timings and targets."""
    seed_everything(0)
    results: dict = {"mode": "quick" if quick else "full",
                     "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
                     "machine": machine_info(device)}
    start = time.perf_counter()
    for name in names:
        began = time.perf_counter()
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        result = BENCHMARKS[name](quick=quick, device=device)
        result["bench_s"] = time.perf_counter() - began
        if name == "chain_run":
            results.setdefault("mcts_step", {})["chain_run"] = result
        else:
            results.setdefault(name, {}).update(result)
        gc.collect()
    results["total_s"] = time.perf_counter() - start
    results["machine"]["load_average_end"] = load_average()
    results["targets"] = check_targets(results)
    return results


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    results = run_all(args.names, quick=args.quick, device=resolve_device(args.device))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    machine = results["machine"]
    print(f"hx benchmarks ({results['mode']}) on {machine['cpu']}, {machine['cpu_count']} CPUs, "
          f"torch {machine['torch']} with {machine['torch_threads']} threads, device {machine['device']}; "
          f"load average {machine['load_average_start']} -> {machine['load_average_end']}; "
          f"{results['total_s']:.0f} s in all")
    print(format_table(results))
    print(f"\nwritten: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
