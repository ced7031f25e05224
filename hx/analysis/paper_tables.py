"""The paper's tables rebuilt from configs and MLflow runs, beside the published numbers.

Each builder returns a :class:`Table`, which renders as an aligned terminal table, Markdown and CSV:

- :func:`table1`: SAC hyper-parameters per method, composed from the method presets (Hydra's compose
  API, nothing instantiated) or read from runs' params; cells that differ from the supplement get ``*``.
- :func:`table2`: mean +- std of ``final_return`` per (task agent's SAC set, method, warm-up) over
  seeds, the published value beside it and the difference in units of the published std.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

from hx.analysis import paper
from hx.analysis.aggregate import Stats, as_bool, field, summarize
from hx.analysis.robust import MIN_SEEDS_FOR_INTERVAL, iqm_cell
from hx.analysis.table_format import Table, csv_float, number_text

MARK = "*"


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


TABLE1_NAMES = tuple(m for m, _ in paper.TABLE1_METHODS)  # Table 1's methods, in its order


def compose_sac(methods: Sequence[str] = TABLE1_NAMES,
                env: str = "halfcheetah", overrides: Sequence[str] = ()) -> dict[str, dict]:
    """Each method preset's resolved ``sac.*`` as Table 1's rows, composed as ``hx-run --cfg job
    env=<env> method=<m>`` would (Hydra's compose API; nothing is instantiated)."""
    from hydra import compose, initialize_config_dir

    from hx import config_dir
    from hx.core.config import values

    out = {}
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        for method in methods:
            cfg = compose(config_name="config", overrides=[f"env={env}", f"method={method}", *overrides])
            out[method] = _sac_row(values(cfg.sac))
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
            distinct = list(dict.fromkeys(number_text(v) for v in seen))
            if not seen:
                row.append("no runs")
                continue
            differs = any(not _same(v, published) for v in seen)
            shown = " / ".join(distinct)
            row.append(f"{shown}{MARK} (paper {number_text(published)})" if differs else shown)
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
    values: tuple[float, ...] = ()

    @cached_property
    def robust(self) -> tuple[str, dict]:
        """IQM over the seeds as a cell and its CSV fields, with its bootstrap 95% interval from
        MIN_SEEDS_FOR_INTERVAL seeds (hx.analysis.robust.iqm_cell)."""
        return iqm_cell([self.values], digits=0)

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
        return f"{self.stats.format(digits=0)} | IQM {self.robust[0]} vs {pub}: {self.z:+.2f} sd"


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
    cells = {k: Cell(k[0], k[1], k[2], summarize(v for _, v in vs), paper.TABLE2[k], tuple(s for s, _ in vs),
                     tuple(v for _, v in vs)) for k, vs in values.items()}
    notes = []
    if unfinished:
        notes.append(f"{len(unfinished)} run(s) without {metric} (failed or still running) left out: "
                     f"{', '.join(unfinished[:8])}{' ...' if len(unfinished) > 8 else ''}.")
    if other:
        notes.append(f"{other} run(s) outside Table 2's cells (other methods, or no transfer.agent.name) ignored.")
    return cells, notes


def _scale_note(runs: Sequence) -> str:
    """The scales and transfer budgets of ``runs`` (at least one), against the paper's."""
    scales = sorted({r.data.tags.get("scale", "?") for r in runs})
    steps = sorted({r.data.params.get("transfer.total_steps", "?") for r in runs})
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
                "mean": csv_float(cell.stats.mean), "std": csv_float(cell.stats.std),
                **{k: csv_float(v) if v != "" else "" for k, v in cell.robust[1].items()},
                "paper_mean": cell.published[0], "paper_std": cell.published[1], "z": csv_float(cell.z),
                "seeds": " ".join(cell.seeds),
            })
        rows.append(row)
    notes = [
        f"Cells: hx's {metric}, mean +- sample std (ddof=1) over seeds (n) | IQM over the same seeds (its "
        f"bootstrap 95% CI from {MIN_SEEDS_FOR_INTERVAL} seeds; below, the interval would be the lowest to the "
        "highest seed), vs the published mean +- std; then (hx mean - published mean) / published std.",
        *(f"{label.split(' (')[0]}: {label}" for _, label in paper.TABLE2_ROWS),
        *([f"From {source}."] if source else []),
        *notes,
        *([_scale_note(counted)] if counted else []),
        paper.SAC_VERSION_NOTE,
        f"Published: {paper.SOURCE}",
    ]
    return Table("table2", f"Table 2: HalfCheetah {metric} after transfer", header, rows, notes, records)
