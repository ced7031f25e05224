"""``python -m benchmarks.projection``: the hours of each paper-scale run of a study, projected from a
short window of the real run on this machine's device (docs/claims_study.md, "At paper scale").

For every distinct run of the study (its jobs with the seed and the scale taken out), the real
``hx-run ... scale=paper`` starts in a temporary store, logging every ``fit.every`` steps, and is
stopped after ``--seconds`` (SIGKILL: what it logged stays in the store). The wall time at each
logged step comes from the metrics' timestamps. A run's later steps cost more than its first ones
(a refit of ``epochs`` passes over a buffer that grows; the imagined schedule after each refit is
the same size), so the cost per step after the warm-up is fitted as ``a + b * step`` by least
squares over the logged intervals and integrated to the run's last step. A transfer has two stages:
the exploration (its steps, projected as above) and the task agent's (one SAC update per step, a
constant cost per step), measured in a second window whose exploration is cut to its warm-up.

The projection is an estimate: it assumes the growth stays linear (a fit by ``steps``, not
``epochs``, does not grow) and that a run's episodes keep their length. Each row says how many
steps its window measured; a window that logged fewer than three intervals gets no projection.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.chain_run import timed_hx_run

REPO = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Kind:
    """One distinct run of a study: its overrides without seed and scale, and how many seeds it has."""

    label: str
    overrides: tuple[str, ...]
    seeds: int


def study_kinds(path: Path) -> list[Kind]:
    """The study file's jobs grouped by everything but their seed and scale, in the file's order."""
    from hx.study.study_file import load_study

    kinds: dict[tuple[str, ...], int] = {}
    for job in load_study(path).jobs:
        key = tuple(o for o in job.overrides if not o.startswith(("seed=", "scale=")))
        kinds[key] = kinds.get(key, 0) + 1
    return [Kind(" ".join(key), key, n) for key, n in kinds.items()]


def fit_rate(steps: Sequence[float], walls: Sequence[float]) -> tuple[float, float]:
    """(a, b) of the seconds per step ``a + b * step`` that fit the logged (step, wall) points best:
    each interval's seconds per step against its middle step, weighted by its length."""
    s, w = np.asarray(steps, dtype=float), np.asarray(walls, dtype=float)
    length = np.diff(s)
    keep = length > 0
    rate, middle, weight = np.diff(w)[keep] / length[keep], (s[1:] + s[:-1])[keep] / 2, length[keep]
    if rate.size < 3:
        raise ValueError(f"{rate.size} logged intervals: at least 3 are needed to fit a cost per step")
    design = np.stack([np.ones_like(middle), middle], axis=1) * np.sqrt(weight)[:, None]
    (a, b), *_ = np.linalg.lstsq(design, rate * np.sqrt(weight), rcond=None)
    if a + b * s[-1] <= 0:  # a fall the data cannot carry to the run's end: the mean rate instead
        a, b = float(np.average(rate, weights=weight)), 0.0
    return float(a), float(b)


def project(steps: Sequence[float], walls: Sequence[float], last_step: float) -> float:
    """Seconds from the first logged step to ``last_step``: the measured part, then the fitted cost
    per step integrated over the steps the window did not reach."""
    a, b = fit_rate(steps, walls)
    done, reached = walls[-1] - walls[0], float(steps[-1])
    rest = a * (last_step - reached) + b * (last_step**2 - reached**2) / 2
    return done + max(rest, 0.0)


def logged_points(db: Path, after: float = 0) -> tuple[list[int], list[float]]:
    """(steps, seconds) of a store's one run: the latest timestamp logged at each step above ``after``,
    in seconds from the run's start."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{db}")
    (run,) = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
    latest: dict[int, int] = {}
    for key in run.data.metrics:
        for m in client.get_metric_history(run.info.run_id, key):
            if m.step > after:
                latest[m.step] = max(latest.get(m.step, 0), m.timestamp)
    steps = sorted(latest)
    return steps, [(latest[s] - run.info.start_time) / 1000 for s in steps]


def window(overrides: Sequence[str], seconds: float, tmp: Path) -> bool:
    """Run ``hx-run overrides`` in ``tmp`` for at most ``seconds`` (then it is killed, and what it
    logged stays in ``tmp/mlflow.db``); whether it finished in them."""
    _, timed_out = timed_hx_run(list(overrides), tmp, seconds)
    return not timed_out


def stage(overrides: Sequence[str], *, after: int, end: int, seconds: float, lead: bool) -> tuple[float, int]:
    """(projected seconds, last step the window logged) of the steps ``after``-``end`` of a run, from a
    window of ``seconds``; ``lead`` adds the seconds before ``after`` (start-up, warm-up) as measured."""
    with tempfile.TemporaryDirectory(prefix="hx-projection-") as tmp:
        finished = window(overrides, seconds, Path(tmp))
        steps, walls = logged_points(Path(tmp) / "mlflow.db")
    kept = [(s, w) for s, w in zip(steps, walls, strict=True) if after < s <= end]
    if not kept:
        raise ValueError(f"no step after {after} logged in {seconds:.0f} s")
    first = kept[0][1] if lead else 0.0
    if finished:
        return (kept[-1][1] if lead else kept[-1][1] - kept[0][1]), kept[-1][0]
    xs, ws = zip(*kept, strict=True)
    return first + project(xs, ws, end), kept[-1][0]


def measure(kind: Kind, *, scale: str, device: str, seconds: float) -> dict:
    """The projection of one kind: the steps its windows reached and the projected hours of one run
    (None, with the reason, where a window logged too little)."""
    from benchmarks.builders import compose_config

    base = [*kind.overrides, f"scale={scale}", f"device={device}", "seed=0"]
    cfg = compose_config(base)
    row: dict = {"run": kind.label, "seeds": kind.seeds, "window_s": seconds, "reached": []}
    explores = bool(cfg.policy.get("_target_"))
    discrete = cfg.env.family == "discrete"
    explore_end = int(cfg.experiment.episodes if discrete else cfg.experiment.steps)
    total = 0.0
    try:
        if explores:  # logging at every refit, so that the window sees the cost grow
            every = [] if discrete else [f"experiment.log_every={int(cfg.model.fit.every)}"]
            after = 0 if discrete else int(cfg.experiment.warmup_steps)
            part, reached = stage([*base, *every], after=after, end=explore_end, seconds=seconds, lead=True)
            total += part
            row["reached"].append(reached)
        if str(cfg.experiment._target_).endswith(".Transfer"):  # the task agent's stage: one SAC update per step
            tr = cfg.transfer
            end = int(tr.total_steps) + (explore_end if tr.budget == "task" else 0)
            warmup = int(tr.warmup_steps) if tr.warmup else 0
            if explores:  # its window explores only through the warm-up and one refit (measured above)
                cut = int(cfg.experiment.warmup_steps) + int(cfg.model.fit.every)
                part, reached = stage([*base, f"experiment.steps={cut}"], after=cut + warmup,
                                      end=end - explore_end + cut, seconds=seconds, lead=False)
            else:
                part, reached = stage(base, after=warmup, end=end, seconds=seconds, lead=True)
            total += part
            row["reached"].append(reached)
    except ValueError as err:
        row.update(projected_h=None, why=str(err))
        return row
    row["projected_h"] = total / 3600
    return row


def duration(hours: float) -> str:
    """``2.35 h``, or minutes under an hour (``4.2 min``)."""
    return f"{hours:.2f} h" if hours >= 1 else f"{hours * 60:.1f} min"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.projection", description=__doc__.split("\n\n")[0])
    parser.add_argument("--study", type=Path, default=REPO / "studies" / "claims.yaml")
    parser.add_argument("--only", default="", help="only the runs whose overrides contain this text")
    parser.add_argument("--scale", default="paper", help="the scale to project (smoke: a check of the script)")
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--seconds", type=float, default=90, help="the window of each run (and of a task stage)")
    parser.add_argument("--out", type=Path, default=None, help="also write the rows as JSON here")
    args = parser.parse_args(argv)
    kinds = [k for k in study_kinds(args.study) if args.only in k.label]
    if not kinds:
        parser.error(f"--only {args.only!r}: no run of {args.study} matches")
    rows = []
    for kind in kinds:
        print(f"[projection] {kind.label} scale={args.scale}: a window of {args.seconds:.0f} s ...",
              file=sys.stderr, flush=True)
        rows.append(measure(kind, scale=args.scale, device=args.device, seconds=args.seconds))
    print(f"| run (scale={args.scale}, device={args.device}) | seeds | steps the windows reached | projected per run "
          "| for its seeds |\n|---|---|---|---|---|")
    for r in rows:
        h = r["projected_h"]
        reached = " + ".join(str(n) for n in r["reached"]) or "-"
        print(f"| {r['run']} | {r['seeds']} | {reached} in {r['window_s']:.0f} s each | "
              + (f"{duration(h)} | {duration(h * r['seeds'])} |" if h is not None else f"- ({r['why']}) | - |"))
    known = [r["projected_h"] * r["seeds"] for r in rows if r["projected_h"] is not None]
    print(f"\nall projected runs: {duration(sum(known))} on one device, one run at a time "
          f"({len(known)} of {len(rows)} runs projected)")
    if args.out:
        args.out.write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
