"""Per-seed tables of exported runs: the final value of a metric and the step at which each run got there.

    python -m hx.analysis.runs_table results/fidelity2 --metric cells_visited
    python -m hx.analysis.runs_table results/fidelity2 --metric angle_bins_visited --reach 390 --group acrobot

One row per (group, method) - the group is the first part of the job's name, ``antmaze`` in
``antmaze/antmaze-ours-s0`` -, one column per seed: the final value and, in brackets, the first
logged step at which the run reached it (or ``--reach``'s value: "never" when it did not), then the
mean +- sample std over the seeds, the time per run (the minutes its processes ran, where a study
runner counted them over its resumes; else from its start to its end, stops included) and the
runs' commits.
"""
from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from hx.analysis.export import ExportedRun, load_exports


def first_step(run: ExportedRun, metric: str, level: float) -> int | None:
    """The first logged step at which ``metric`` is at least ``level``; None if never."""
    for step, value in zip(*run.curve(metric), strict=True):
        if value >= level - 1e-9:
            return step
    return None


def markdown(runs: list[ExportedRun], metric: str, reach: float | None = None) -> str:
    """The table (module docstring) in Markdown."""
    rows: dict[tuple[str, str], list[ExportedRun]] = defaultdict(list)
    for run in runs:
        if metric in run.metrics:
            rows[(run.job.split("/")[0], run.method)].append(run)
    seeds = sorted({r.seed for group in rows.values() for r in group})
    head = "| group | method | " + " | ".join(f"seed {s}" for s in seeds) + " | mean +- std | wall per run | commit |"
    lines = [head, "|" + "---|" * (len(seeds) + 5)]
    for (group, method), found in sorted(rows.items()):
        by_seed = {r.seed: r for r in found}
        cells, finals = [], []
        for s in seeds:
            seed_run = by_seed.get(s)
            if seed_run is None:
                cells.append("not run")
                continue
            final = seed_run.final(metric)
            finals.append(final)
            target = final if reach is None else reach
            at = first_step(seed_run, metric, target)
            where = f"{target:g} at {at}" if at is not None else f"{target:g} never"
            cells.append(f"{final:g} ({where})")
        x = np.asarray(finals, dtype=np.float64)
        spread = f"{x.mean():.3g} +- {x.std(ddof=1):.2g}" if x.size > 1 else (f"{x[0]:.3g}" if x.size else "-")
        walls = [r.seconds / 60 for r in found if r.seconds]
        wall = f"{min(walls):.0f}-{max(walls):.0f} min" if walls else "-"
        commits = ", ".join(sorted({r.identity.get("git_commit", "?")[:7] for r in found}))
        lines.append(f"| {group} | {method} | " + " | ".join(cells) + f" | {spread} | {wall} | {commits} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hx.analysis.runs_table", description=__doc__.split("\n")[0])
    parser.add_argument("exports", type=Path, help="a directory of exported runs (results/<study>)")
    parser.add_argument("--metric", required=True, help="the metric, e.g. cells_visited, angle_bins_visited")
    parser.add_argument("--reach", type=float, default=None, help="report the step at this value instead of the final")
    parser.add_argument("--group", default=None, help="only the jobs of groups starting with this")
    args = parser.parse_args(argv)
    runs = [r for r in load_exports(args.exports) if args.group is None or r.job.startswith(args.group)]
    print(markdown(runs, args.metric, args.reach), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
