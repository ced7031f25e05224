"""The chain's table: episodes to full coverage per method (median and range over seeds, and where
the seeds that never got there stopped), and the final transitions explored with its IQM."""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from statistics import median

from hx.analysis import paper
from hx.analysis.aggregate import Stats, summarize
from hx.analysis.robust import MIN_SEEDS_FOR_INTERVAL, iqm_cell
from hx.analysis.table_format import Table, csv_float, method_sort_key, number_text


@dataclass(frozen=True)
class ChainRow:
    """Episodes to full coverage of one method's seeds, and where the others stopped."""

    method: str
    reached: tuple[float, ...]      # episodes_to_full of the seeds that tried every transition
    stalled: tuple[float, ...]      # final_transitions_explored of the seeds that did not
    episodes: tuple[str, ...]       # the episode budget (param experiment.episodes) of the stalled seeds
    final: Stats                    # final_transitions_explored over all seeds
    finals: tuple[float, ...] = ()  # the same, per seed

    @cached_property
    def robust(self) -> tuple[str, dict]:
        """IQM of final_transitions_explored over the seeds as a cell and its CSV fields, with its
        bootstrap 95% interval from MIN_SEEDS_FOR_INTERVAL seeds (hx.analysis.robust.iqm_cell)."""
        return iqm_cell([self.finals], digits=3)

    @property
    def n(self) -> int:
        return len(self.reached) + len(self.stalled)

    def format(self) -> str:
        parts = []
        if self.reached:
            lo, hi = min(self.reached), max(self.reached)
            spread = number_text(lo) if lo == hi else f"{number_text(lo)}-{number_text(hi)}"
            parts.append(f"{number_text(float(median(self.reached)))} [{spread}] ({len(self.reached)}/{self.n} full)")
        if self.stalled:
            lo, hi = min(self.stalled), max(self.stalled)
            where = f"{lo:.2f}" if lo == hi else f"{lo:.2f}-{hi:.2f}"
            eps = "/".join(sorted(set(self.episodes)))
            parts.append(f"others {where} at ep {eps}" if self.reached else f"not full; {where} at ep {eps}")
        return "; ".join(parts) if parts else "no runs"


def chain_rows(runs: Sequence) -> list[ChainRow]:
    """Per method (paper order), the chain's episodes to full coverage over its finished runs."""
    by_method: dict[str, list] = {}
    for run in runs:
        if "final_transitions_explored" in run.data.metrics:
            by_method.setdefault(run.data.tags.get("method"), []).append(run)
    rows = []
    for method in sorted(by_method, key=method_sort_key):
        rs = by_method[method]
        reached = tuple(r.data.metrics["episodes_to_full"] for r in rs if "episodes_to_full" in r.data.metrics)
        stalled_runs = [r for r in rs if "episodes_to_full" not in r.data.metrics]
        rows.append(ChainRow(
            method, reached,
            tuple(r.data.metrics["final_transitions_explored"] for r in stalled_runs),
            tuple(r.data.params.get("experiment.episodes", "?") for r in stalled_runs),
            summarize(r.data.metrics["final_transitions_explored"] for r in rs),
            tuple(r.data.metrics["final_transitions_explored"] for r in rs),
        ))
    return rows


def chain(runs: Sequence, source: str = "") -> Table:
    """Episodes to full coverage per method: ``median [min-max] (k/n full)`` over the seeds that got
    there, and the range of transitions explored at the last episode for those that did not."""
    chain_runs = [r for r in runs if r.data.tags.get("experiment", "explore") == "explore"]
    rows = chain_rows(chain_runs)
    left_out = len(chain_runs) - sum(r.n for r in rows)
    header = ["method", "seeds", "episodes to full coverage", "final transitions explored", "IQM [95% CI]"]
    table_rows = [[r.method, str(r.n), r.format(), r.final.format(), r.robust[0]] for r in rows]
    notes = ["Episodes to full coverage: median [range] over the seeds that tried every (state, action) "
             "transition; seeds that never did are counted in k/n and shown by where they stopped.",
             "Final transitions explored: mean +- sample std (ddof=1) over seeds; IQM over the same seeds "
             f"(below 4 seeds it is the mean), with its stratified bootstrap 95% interval from "
             f"{MIN_SEEDS_FOR_INTERVAL} seeds: below that the interval is exactly the lowest to the highest seed."]
    if source:
        notes.append(f"From {source}.")
    if left_out:
        notes.append(f"{left_out} run(s) without final_transitions_explored (failed or still running) left out.")
    notes.append(paper.CHAIN_NOTE)
    records = [{"method": r.method, "seeds": r.n, "full": len(r.reached),
                "episodes_to_full_median": number_text(float(median(r.reached))) if r.reached else "",
                "episodes_to_full_min": number_text(min(r.reached)) if r.reached else "",
                "episodes_to_full_max": number_text(max(r.reached)) if r.reached else "",
                "final_transitions_explored_mean": csv_float(r.final.mean),
                "final_transitions_explored_std": csv_float(r.final.std),
                **{("final_transitions_explored_iqm" if k == "iqm" else k): csv_float(v) if v != "" else ""
                   for k, v in r.robust[1].items()}} for r in rows]
    return Table("chain", "The chain: episodes to full coverage", header, table_rows, notes, records or None)
