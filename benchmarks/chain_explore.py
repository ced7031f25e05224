"""``chain_explore``: wall time to full coverage of the chain, ``method=ours`` beside ``method=disagreement``.

Each round runs ``hx-run env=chain method=<m> seed=<s>`` for both methods, one after the other, in
subprocesses (the real entry point: start-up, config, MLflow logging and artifacts included), each
stopping at the first episode with every transition tried (``experiment.stop_when_complete``, the
default). A round uses its own seed (0, 1, ...), the same for both methods. Reported per method:
wall seconds, episodes to full coverage, and ``ours_vs_disagreement_to_full``, the ratio of the
medians of the wall times (target <= 3, issue 14). A run that has not tried every transition by
``experiment.episodes`` counts with its whole wall time and ``episodes_to_full`` null. ``--quick``'s
runs start from a copy of one empty store (:mod:`benchmarks.empty_store`); the full ones create theirs.
"""
from __future__ import annotations

import statistics
import sys
import tempfile
from pathlib import Path

import torch

from benchmarks.chain_run import timed_hx_run
from benchmarks.empty_store import copy_empty_store
from benchmarks.timing import stats

METHODS = ("ours", "disagreement")
FULL = {"rounds": 3, "overrides": []}
QUICK = {"rounds": 1, "overrides": ["scale=smoke", "experiment.episodes=1", "env.n_states=10"]}
TIMEOUT_S = 1800


def one_run(method: str, seed: int, overrides: list[str], device: torch.device, *, empty_store: bool = False) -> dict:
    """One chain run to full coverage in a temporary store (``empty_store``: a copy of the empty store,
    else the one the run creates): its wall time and episodes to full."""
    from mlflow.tracking import MlflowClient

    args = ["env=chain", f"method={method}", f"seed={seed}", f"device={device}", *overrides]
    with tempfile.TemporaryDirectory(prefix="hx-bench-") as tmp:
        if empty_store:
            copy_empty_store(Path(tmp) / "mlflow.db")
        wall, timed_out = timed_hx_run(args, Path(tmp), TIMEOUT_S)
        if timed_out:
            raise RuntimeError(f"hx-run {' '.join(args)} did not finish in {TIMEOUT_S} s")
        client = MlflowClient(tracking_uri=f"sqlite:///{Path(tmp) / 'mlflow.db'}")
        run = client.search_runs([client.get_experiment_by_name("hx").experiment_id])[0]
        full = run.data.metrics.get("episodes_to_full")
    return {"command": "hx-run " + " ".join(args), "wall_s": wall,
            "episodes_to_full": None if full is None else int(full)}


def run(*, quick: bool, device: torch.device) -> dict:
    """Alternate the two methods for the rounds; the per-method runs, statistics and the ratio."""
    sizes = QUICK if quick else FULL
    runs: dict[str, list[dict]] = {m: [] for m in METHODS}
    for seed in range(sizes["rounds"]):
        for method in METHODS:
            runs[method].append(one_run(method, seed, sizes["overrides"], device, empty_store=quick))
            print(f"[bench] chain_explore: {runs[method][-1]['command']}: {runs[method][-1]['wall_s']:.0f} s, "
                  f"full at episode {runs[method][-1]['episodes_to_full']}", file=sys.stderr, flush=True)
    walls = {m: [r["wall_s"] for r in runs[m]] for m in METHODS}
    return {
        "runs": runs,
        "ours_wall_s": stats(walls["ours"], "s"),
        "disagreement_wall_s": stats(walls["disagreement"], "s"),
        "ours_vs_disagreement_to_full": statistics.median(walls["ours"]) / statistics.median(walls["disagreement"]),
    }
