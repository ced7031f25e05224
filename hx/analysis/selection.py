"""Which runs an ``hx-report`` command reads, and how it keeps their settings apart.

:func:`select` picks the runs (a sweep's children, the newest sweep of a name, or every run matching
a filter) and counts one run per experiment (hx.analysis.export.unique_runs); :func:`per_setting`
builds a table once per setting when a method's runs differ in one (hx.analysis.settings), so that a
table whose cells know nothing of settings (Table 2, the chain) never pools two settings as seeds.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from hx.analysis import settings, store
from hx.analysis.aggregate import group
from hx.analysis.export import unique_runs
from hx.analysis.store import NoRuns
from hx.analysis.table_format import Table


@dataclass
class Selection:
    runs: list
    parent_id: str | None
    source: str
    notes: list[str] = field(default_factory=list)  # what was counted: duplicates dropped, the scales


def counted(selection: Selection, scale: str | None) -> Selection:
    """Only the runs at ``scale`` (when given), one per (method, env, seed, scale and every other
    override: hx.analysis.export.unique_runs); notes that say what was dropped and which scales remain."""
    runs = selection.runs
    if scale:
        runs = [r for r in runs if r.data.tags.get("scale") == scale]
        if not runs:
            there = sorted({r.data.tags.get("scale", "?") for r in selection.runs})
            raise NoRuns(f"none of {selection.source} ({len(selection.runs)} runs) is at scale={scale}; "
                         f"their scales: {', '.join(there)}")
    kept, dropped = unique_runs(runs)
    notes = []
    if dropped:
        shown = ", ".join(r.info.run_id[:8] for r in dropped[:8]) + (" ..." if len(dropped) > 8 else "")
        notes.append(f"One run counted per (method, env, seed, scale and every other override): {len(dropped)} "
                     f"duplicate run(s) dropped ({shown}); the newest finished one of each is kept.")
    scales = sorted({r.data.tags.get("scale", "?") for r in kept})
    notes.append(f"Runs at scale={', '.join(scales)}"
                 + (" (each scale its own group; --scale reads one)." if len(scales) > 1 else "."))
    return Selection(kept, selection.parent_id, selection.source + (f" at scale={scale}" if scale else ""), notes)


def noted(table: Table, selection: Selection) -> Table:
    """The table with the selection's notes after its own."""
    table.notes.extend(selection.notes)
    return table


def select(client, args, default_sweep: str | None, fallback: dict | None) -> Selection:
    """The runs a command reads: ``--parent``'s children, else the newest ``--sweep`` (or the
    command's default sweep), else - for the default only - every run matching ``fallback``."""
    if args.parent:
        try:
            parent = client.get_run(args.parent)
        except Exception:
            raise NoRuns(f"no run {args.parent!r} in the store at {client.tracking_uri}") from None
        runs = store.find_runs(client, args.experiment, parent=args.parent)
        selection = Selection(runs, args.parent, f"the children of sweep run {store.describe(parent)}")
    else:
        name = args.sweep or default_sweep
        parent = store.latest_sweep(client, name, args.experiment)  # name None: the newest of any name
        if parent is not None:
            runs = store.find_runs(client, args.experiment, parent=parent.info.run_id)
            selection = Selection(runs, parent.info.run_id,
                                  f"the children of the newest {parent.data.tags.get(store.SWEEP_NAME_TAG)} "
                                  f"sweep, run {store.describe(parent)}")
        elif fallback is not None and not args.sweep:
            runs = store.find_runs(client, args.experiment, **fallback)
            shown = ", ".join(f"{k}={v}" for k, v in fallback.items())
            selection = Selection(runs, None, f"every run with {shown} (no {name} sweep in the store)")
        else:
            what = f"sweep named {name!r}" if name else "sweep"
            raise NoRuns(f"no {what} in experiment {args.experiment!r} of the store at {client.tracking_uri}")
    if not selection.runs:
        raise NoRuns(f"no matching runs in experiment {args.experiment!r} of the store at {client.tracking_uri}: "
                     f"looked for {selection.source}")
    return counted(selection, args.scale)


def setting_labels(runs: Sequence, cell: Sequence[str]) -> dict[str, str]:
    """run id -> the label of its setting among the runs of its ``cell`` (the fields a table's cell
    is made of, e.g. its method) on its env: "" where they share one setting."""
    labels = {}
    for scoped in group(runs, ("env", *cell)).values():
        for setting, rs in settings.split(scoped).items():
            labels.update({r.info.run_id: setting.label for r in rs})
    return labels


def per_setting(build: Callable[[list], Table], runs: Sequence, cell: Sequence[str]) -> Table:
    """``build(runs)``, or, when the runs of one cell differ in a setting, one table per setting
    merged into one: each row's first column ends with the setting's label (records gain a
    ``setting`` field), and a note says so."""
    labels = setting_labels(runs, cell)
    slices: dict[str, list] = {}
    for run in runs:
        slices.setdefault(labels[run.info.run_id], []).append(run)
    if len(slices) == 1:
        return build(list(runs))
    tables = {label: build(slices[label]) for label in sorted(slices)}
    order = [row[0] for row in build(list(runs)).rows]  # the table's own row order (the paper's methods)
    first = next(iter(tables.values()))
    labelled, records, notes = [], [], []
    for label, table in tables.items():
        labelled += [(order.index(row[0]) if row[0] in order else len(order), label, row) for row in table.rows]
        records += [{"setting": label, **record} for record in table.records or []]
        notes += [n for n in table.notes if n not in notes]
    rows = [[f"{row[0]} {label}".rstrip(), *row[1:]] for _, label, row in sorted(labelled, key=lambda t: t[:2])]
    shown = "; ".join(label for label in tables if label)
    rest = " (a row without one: the runs of its cell share one setting)" if "" in tables else ""
    notes.insert(0, f"Runs of one {'/'.join(cell)} that differ in a setting are rows of their own, labelled by it: "
                    f"{shown}{rest}.")
    return Table(first.name, first.title, first.header, rows, notes, records or None)


def pooled_notes(runs: Sequence, scope: Sequence[str | None], setting_keys: Sequence[str] | None) -> list[str]:
    """The notes a report adds when ``--by`` (``setting_keys``) leaves settings that differ inside a
    group of ``scope`` (panel, method, ...) pooled as seeds: one per such setting, with its values."""
    if setting_keys is None:
        return []
    out: dict[str, set[str]] = {}
    for scoped in group(runs, [k for k in scope if k]).values():
        for key, values in settings.pooled(scoped, setting_keys).items():
            out.setdefault(key, set()).update(values)
    return [f"Pooled as seeds, as --by asked: {key} = {', '.join(sorted(values))}."
            for key, values in sorted(out.items())]


TABLE2_CELL = ("method", "transfer.warmup", "transfer.agent.name")  # what a Table 2 cell is made of


def chain_per_setting(runs: Sequence, source: str = "") -> Table:
    """The chain's table (hx.analysis.chain_coverage_table.chain), a row per method and setting."""
    from hx.analysis.chain_coverage_table import chain

    return per_setting(lambda rs: chain(rs, source=source), runs, ("method",))


def table2_per_setting(runs: Sequence, source: str = "") -> Table:
    """Table 2 (hx.analysis.paper_tables.table2), its rows once per setting where a cell's runs differ."""
    from hx.analysis.paper_tables import table2

    return per_setting(lambda rs: table2(rs, source=source), runs, TABLE2_CELL)
