"""The paper's tables rebuilt from configs and MLflow runs, beside the published numbers.

Each builder returns a :class:`Table`, which renders as an aligned terminal table, Markdown and CSV:

- :func:`table1`: SAC hyper-parameters per method, composed from the method presets (Hydra's compose
  API, nothing instantiated) or read from runs' params; cells that differ from the supplement get ``*``.
- :func:`table2`: mean +- std of ``final_return`` per (task agent's SAC set, method, warm-up) over
  seeds, the published value beside it and the difference in units of the published std.
- :func:`chain`: episodes to full coverage of the chain per method: median and range over seeds.
"""
from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field as dc_field
from statistics import median
from typing import Sequence

from hx.analysis import paper
from hx.analysis.aggregate import Stats, as_bool, field, summarize

METHOD_ORDER = ("ours", "max", "disagreement", "disagreement_diff", "icm", "rnd", "rnd_bonus", "psne", "sac", "random")
MARK = "*"


def method_sort_key(method: str | None) -> tuple:
    return (METHOD_ORDER.index(method) if method in METHOD_ORDER else len(METHOD_ORDER), str(method))


@dataclass
class Table:
    """A table to print and save: a header, rows of strings, notes under it; ``records`` (dicts) are what
    the CSV holds when the cells are composite (Table 2), else the CSV is the displayed table."""

    name: str
    title: str
    header: list[str]
    rows: list[list[str]]
    notes: list[str] = dc_field(default_factory=list)
    records: list[dict] | None = None

    def cell(self, row: str, column: str) -> str:
        """The cell in the row whose first entry is ``row`` and the column headed ``column``."""
        j = self.header.index(column)
        for r in self.rows:
            if r[0] == row:
                return r[j]
        raise KeyError(row)

    def text(self) -> str:
        widths = [max(len(str(r[j])) for r in [self.header, *self.rows]) for j in range(len(self.header))]
        line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
        out = [self.title, "", line(self.header), "  ".join("-" * w for w in widths)]
        out += [line(r) for r in self.rows]
        if self.notes:
            out += [""] + [f"  {n}" for n in self.notes]
        return "\n".join(out) + "\n"

    def markdown(self) -> str:
        esc = lambda c: str(c).replace("|", "\\|")  # noqa: E731
        out = [f"### {self.title}", "", "| " + " | ".join(esc(c) for c in self.header) + " |",
               "|" + "---|" * len(self.header)]
        out += ["| " + " | ".join(esc(c) for c in r) + " |" for r in self.rows]
        if self.notes:
            out += [""] + [f"- {n}" for n in self.notes]
        return "\n".join(out) + "\n"

    def csv(self) -> str:
        buf = io.StringIO()
        if self.records:
            writer = csv.DictWriter(buf, fieldnames=list(self.records[0]), lineterminator="\n")
            writer.writeheader()
            writer.writerows(self.records)
        else:
            writer = csv.writer(buf, lineterminator="\n")
            writer.writerow(self.header)
            writer.writerows(self.rows)
        return buf.getvalue()


def _num(value) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_num(v) for v in value) + "]"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if float(value).is_integer() and abs(value) >= 1:
        return str(int(value))
    if 0 < abs(value) < 0.01:  # the supplement's notation: 1e-3, 5e-3, 3e-4
        mantissa, exponent = f"{value:.6e}".split("e")
        return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"
    return f"{value:g}"


def _same(value, published) -> bool:
    try:
        return math.isclose(float(value), float(published), rel_tol=1e-9)
    except (TypeError, ValueError):
        return False


# --- Table 1 ---------------------------------------------------------------------------------------

SAC_KEYS = ("learning_rate", "batch_size", "alpha", "hidden_sizes", "gamma", "tau", "reward_scale")


def _sac_row(values: dict) -> dict:
    """conf/sac fields -> Table 1's row keys; ``hidden_size`` is the width when every layer has it."""
    out = {k: values[k] for k in SAC_KEYS if k != "hidden_sizes" and k in values}
    sizes = values.get("hidden_sizes")
    if sizes is not None:
        sizes = list(sizes)
        out["hidden_size"] = sizes[0] if len(set(sizes)) == 1 else tuple(sizes)
    return out


def compose_sac(methods: Sequence[str] = tuple(m for m, _ in paper.TABLE1_METHODS),
                env: str = "halfcheetah", overrides: Sequence[str] = ()) -> dict[str, dict]:
    """Each method preset's resolved ``sac.*`` as Table 1's rows, composed as ``hx-run --cfg job
    env=<env> method=<m>`` would (Hydra's compose API; nothing is instantiated)."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from hx.cli import config_dir

    out = {}
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        for method in methods:
            cfg = compose(config_name="config", overrides=[f"env={env}", f"method={method}", *overrides])
            out[method] = _sac_row(OmegaConf.to_container(cfg.sac, resolve=True))
    return out


def _param_value(text: str):
    try:
        return json.loads(text)
    except (TypeError, ValueError):
        return text


def runs_sac(runs: Sequence) -> dict[str, list[dict]]:
    """Per method tag, the ``sac.*`` params of each of its runs as Table 1's rows."""
    out: dict[str, list[dict]] = {}
    for run in runs:
        params = {k: _param_value(run.data.params[f"sac.{k}"]) for k in SAC_KEYS if f"sac.{k}" in run.data.params}
        if params:
            out.setdefault(run.data.tags.get("method"), []).append(_sac_row(params))
    return out


def table1(values: dict[str, dict] | None = None, runs: Sequence | None = None, source: str = "") -> Table:
    """Table 1 laid out as in the supplement, from ``values`` (method -> row key -> value; default
    :func:`compose_sac`) or, when ``runs`` are given, from their params; ``*`` marks a cell that differs
    from the published value, with that value beside it."""
    per_method: dict[str, list[dict]]
    if runs is not None:
        per_method = runs_sac(runs)
        origin = f"params of {len(runs)} runs{' of ' + source if source else ''}"
    else:
        per_method = {m: [v] for m, v in (values if values is not None else compose_sac()).items()}
        origin = source or "the method presets composed with env=halfcheetah (conf/method/*.yaml, conf/sac/*.yaml)"
    header = [""] + [label for _, label in paper.TABLE1_METHODS]
    rows, drifted = [], []
    for key, label in paper.TABLE1_ROWS:
        row = [label]
        for method, _ in paper.TABLE1_METHODS:
            published = paper.TABLE1[method][key]
            seen = [] if method not in per_method else [v.get(key) for v in per_method[method]]
            distinct = list(dict.fromkeys(_num(v) for v in seen))
            if not seen:
                row.append("no runs")
                continue
            differs = any(not _same(v, published) for v in seen)
            shown = " / ".join(distinct)
            row.append(f"{shown}{MARK} (paper {_num(published)})" if differs else shown)
            if differs:
                drifted.append(f"{method}.{key}")
        rows.append(row)
    notes = [f"From {origin}.", f"{MARK} differs from the published value. Published: {paper.SOURCE}"]
    if drifted:
        notes.insert(1, f"Differs from the paper: {', '.join(drifted)}.")
    return Table("table1", "Table 1: SAC hyper-parameters per method", header, rows, notes)


# --- Table 2 ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Cell:
    """One cell of Table 2: hx's stats over seeds beside the published (mean, std)."""

    agent: str
    method: str
    warmup: bool
    stats: Stats
    published: tuple[float, float]
    seeds: tuple[str, ...]

    @property
    def z(self) -> float:
        """(hx mean - published mean) / published std; NaN without runs."""
        if self.stats.n == 0:
            return float("nan")
        return (self.stats.mean - self.published[0]) / self.published[1]

    def format(self) -> str:
        pub = f"{self.published[0]:.0f} +- {self.published[1]:.0f}"
        if self.stats.n == 0:
            return f"no runs (paper {pub})"
        return f"{self.stats.format(digits=0)} vs {pub}: {self.z:+.2f} sd"


def table2_cells(runs: Sequence, metric: str = "final_return") -> tuple[dict[tuple, Cell], list[str]]:
    """The 8 cells of Table 2, keyed (agent, method, warmup), and notes on the runs left out."""
    values: dict[tuple, list[tuple[str, float]]] = {k: [] for k in paper.TABLE2}
    unfinished, other = [], 0
    for run in runs:
        key = (field(run, "params.transfer.agent.name"), run.data.tags.get("method"),
               as_bool(field(run, "params.transfer.warmup")))
        if key not in values:
            other += 1
        elif metric not in run.data.metrics:
            unfinished.append(run.info.run_name or run.info.run_id)
        else:
            values[key].append((run.data.tags.get("seed", "?"), run.data.metrics[metric]))
    cells = {k: Cell(*k, summarize(v for _, v in vs), paper.TABLE2[k], tuple(s for s, _ in vs))
             for k, vs in values.items()}
    notes = []
    if unfinished:
        notes.append(f"{len(unfinished)} run(s) without {metric} (failed or still running) left out: "
                     f"{', '.join(unfinished[:8])}{' ...' if len(unfinished) > 8 else ''}.")
    if other:
        notes.append(f"{other} run(s) outside Table 2's cells (other methods, or no transfer.agent.name) ignored.")
    return cells, notes


def _scale_note(runs: Sequence) -> str | None:
    scales = sorted({r.data.tags.get("scale", "?") for r in runs})
    steps = sorted({r.data.params.get("transfer.total_steps", "?") for r in runs})
    if not runs:
        return None
    text = f"Runs at scale={', '.join(scales)}, transfer.total_steps={', '.join(steps)}"
    if steps != [str(paper.TABLE2_STEPS)]:
        text += f" (the paper: {paper.TABLE2_STEPS}); the z-scores mean little until the sizes match"
    return text + "."


def table2(runs: Sequence, metric: str = "final_return", source: str = "") -> Table:
    """Table 2: rows sac_v1 / exp (param ``transfer.agent.name``), columns ours, ours (warm-up), SAC,
    SAC (warm-up) (tag ``method`` and param ``transfer.warmup``); each cell ``mean +- std (n) vs the
    published mean +- std: (mean - published) / published std``, or "no runs"."""
    transfer = [r for r in runs if r.data.tags.get("experiment", "transfer") == "transfer"]
    cells, notes = table2_cells(transfer, metric)
    counted = [r for r in transfer if metric in r.data.metrics]
    header = ["task agent's SAC set"] + [label for _, _, label in paper.TABLE2_COLUMNS]
    rows, records = [], []
    for agent, label in paper.TABLE2_ROWS:
        row = [label.split(" (")[0]]
        for method, warmup, column in paper.TABLE2_COLUMNS:
            cell = cells[(agent, method, warmup)]
            row.append(cell.format())
            records.append({
                "row": agent, "column": column, "method": method, "warmup": warmup, "n": cell.stats.n,
                "mean": _csv_float(cell.stats.mean), "std": _csv_float(cell.stats.std),
                "paper_mean": cell.published[0], "paper_std": cell.published[1], "z": _csv_float(cell.z),
                "seeds": " ".join(cell.seeds),
            })
        rows.append(row)
    notes = [
        f"Cells: hx's {metric}, mean +- sample std (ddof=1) over seeds (n), vs the published mean +- std; "
        "then (hx mean - published mean) / published std.",
        *(f"{label.split(' (')[0]}: {label}" for _, label in paper.TABLE2_ROWS),
        *([f"From {source}."] if source else []),
        *notes,
        *([_scale_note(counted)] if counted else []),
        paper.SAC_VERSION_NOTE,
        f"Published: {paper.SOURCE}",
    ]
    return Table("table2", f"Table 2: HalfCheetah {metric} after transfer", header, rows, notes, records)


def _csv_float(value: float):
    return "" if math.isnan(value) else round(value, 6)


# --- the chain -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class ChainRow:
    """Episodes to full coverage of one method's seeds, and where the others stopped."""

    method: str
    reached: tuple[float, ...]      # episodes_to_full of the seeds that tried every transition
    stalled: tuple[float, ...]      # final_transitions_explored of the seeds that did not
    episodes: tuple[str, ...]       # the episode budget (param experiment.episodes) of the stalled seeds
    final: Stats                    # final_transitions_explored over all seeds

    @property
    def n(self) -> int:
        return len(self.reached) + len(self.stalled)

    def format(self) -> str:
        parts = []
        if self.reached:
            lo, hi = min(self.reached), max(self.reached)
            spread = _num(lo) if lo == hi else f"{_num(lo)}-{_num(hi)}"
            parts.append(f"{_num(float(median(self.reached)))} [{spread}] ({len(self.reached)}/{self.n} full)")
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
        ))
    return rows


def chain(runs: Sequence, source: str = "") -> Table:
    """Episodes to full coverage per method: ``median [min-max] (k/n full)`` over the seeds that got
    there, and the range of transitions explored at the last episode for those that did not."""
    chain_runs = [r for r in runs if r.data.tags.get("experiment", "explore") == "explore"]
    rows = chain_rows(chain_runs)
    left_out = len(chain_runs) - sum(r.n for r in rows)
    header = ["method", "seeds", "episodes to full coverage", "final transitions explored"]
    table_rows = [[r.method, str(r.n), r.format(), r.final.format()] for r in rows]
    notes = ["Episodes to full coverage: median [range] over the seeds that tried every (state, action) "
             "transition; seeds that never did are counted in k/n and shown by where they stopped.",
             "Final transitions explored: mean +- sample std (ddof=1) over seeds."]
    if source:
        notes.append(f"From {source}.")
    if left_out:
        notes.append(f"{left_out} run(s) without final_transitions_explored (failed or still running) left out.")
    notes.append(paper.CHAIN_NOTE)
    records = [{"method": r.method, "seeds": r.n, "full": len(r.reached),
                "episodes_to_full_median": _num(float(median(r.reached))) if r.reached else "",
                "episodes_to_full_min": _num(min(r.reached)) if r.reached else "",
                "episodes_to_full_max": _num(max(r.reached)) if r.reached else "",
                "final_transitions_explored_mean": _csv_float(r.final.mean),
                "final_transitions_explored_std": _csv_float(r.final.std)} for r in rows]
    return Table("chain", "The chain: episodes to full coverage", header, table_rows, notes, records or None)
