"""Curves in the style of the supplement's figures: per method the mean over seeds as a line, +- one
(sample) std shaded, one colour per method, environment steps on x (episodes for the chain).

:func:`collect` reads the runs' metric histories and aggregates them per panel and label
(:func:`hx.analysis.aggregate.mean_curve`); :func:`figure` draws them; :func:`coverage_curves` and
:func:`return_curves` do both.
"""
from __future__ import annotations

import csv
import io
import zlib
from pathlib import Path
from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hx.analysis import paper
from hx.analysis.aggregate import Curve, as_bool, group, mean_curve
from hx.analysis.store import metric_history
from hx.analysis.table_format import METHOD_ORDER, method_sort_key

COVERAGE_KEYS = ("coverage", "transitions_explored", "states_visited")
EPISODE_KEYS = ("transitions_explored", "states_visited")  # the chain logs per episode
PANEL_NAMES = {"env": "env", "transfer.agent.name": "task agent", "method": "method"}
PANEL_ORDER = {"transfer.agent.name": tuple(agent for agent, _ in paper.TABLE2_ROWS)}  # Table 2's row order
MAX_POINTS = 500
_COLORS = plt.get_cmap("tab10").colors  # type: ignore[attr-defined]  # tab10 is a ListedColormap
LINESTYLES = ("-", "--", ":", "-.")


def color(method: str | None):
    """One fixed colour per method, the same in every figure."""
    i = METHOD_ORDER.index(method) if method in METHOD_ORDER else zlib.crc32(str(method).encode())
    return _COLORS[i % len(_COLORS)]


def label(by: Sequence[str], values: tuple) -> str:
    """``ours``, ``ours (warm-up)``, ...: the values of ``by``; a warm-up flag reads as "(warm-up)"."""
    parts = []
    for key, value in zip(by, values, strict=True):
        if key.endswith("warmup"):
            if as_bool(value):
                parts.append("(warm-up)")
        else:
            parts.append(str(value))
    return " ".join(parts)


def collect(runs: Sequence, key: str, *, client, by: Sequence[str] = ("method",), panel: str | None = "env",
            hold_last: bool | None = None) -> dict[str | None, dict[tuple, Curve]]:
    """{panel value: {values of ``by``: mean +- std curve of ``key``}} over the runs that logged ``key``.

    ``hold_last`` (default: for coverage keys) keeps a run that stopped early at its last value.
    """
    hold = key in COVERAGE_KEYS if hold_last is None else hold_last
    out: dict[str | None, dict[tuple, Curve]] = {}
    panels = group(runs, (panel,)) if panel else {(None,): list(runs)}
    order = PANEL_ORDER.get(panel, ()) if panel is not None else ()
    for (panel_value,), panel_runs in sorted(panels.items(), key=lambda kv: (
            order.index(kv[0][0]) if kv[0][0] in order else len(order), str(kv[0][0]))):
        histories = {r.info.run_id: metric_history(client, r.info.run_id, key) for r in panel_runs}
        grid = None
        steps = [s for s, _ in histories.values() if len(s)]
        if hold and steps:  # held curves run to the panel's last step, so that all end together
            grid = np.unique(np.concatenate(steps))
            if grid.size > MAX_POINTS:
                grid = np.linspace(grid[0], grid[-1], MAX_POINTS)
        curves = {}
        for values, rs in group(panel_runs, by).items():
            curve = mean_curve([histories[r.info.run_id] for r in rs], grid=grid, hold_last=hold,
                               max_points=MAX_POINTS)
            if curve.steps.size and curve.n.max() > 0:
                curves[values] = curve
        if curves:
            ordered = sorted(curves, key=lambda v: (method_sort_key(v[0]), tuple(str(x) for x in v[1:])))
            out[panel_value] = {v: curves[v] for v in ordered}
    return out


def figure(curves: dict[str | None, dict[tuple, Curve]], *, by: Sequence[str] = ("method",),
           panel: str | None = "env", title: str | None = None, xlabel: str = "environment steps",
           ylabel: str = "", ylim: tuple[float, float] | None = None):
    """One panel per panel value: a mean line per label, +- one std shaded; colour by the first of
    ``by`` (the method), line style by the second (e.g. warm-up: solid, none: dashed)."""
    n = max(1, len(curves))
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 3.6), squeeze=False)
    for ax, (panel_value, series) in zip(axes[0], curves.items(), strict=False):  # no curves: one empty panel
        styles: dict[str, str] = {}
        for values, curve in series.items():
            if len(values) > 1 and by[1].endswith("warmup"):
                style = "-" if as_bool(values[1]) else "--"
            elif len(values) > 1:
                style = styles.setdefault(str(values[1]), LINESTYLES[len(styles) % len(LINESTYLES)])
            else:
                style = "-"
            c = color(values[0])
            ax.plot(curve.steps, curve.mean, style, color=c, lw=1.6, label=f"{label(by, values)} (n={curve.n.max()})")
            shade = ~np.isnan(curve.std)
            ax.fill_between(curve.steps, (curve.mean - curve.std), (curve.mean + curve.std), where=shade,
                            color=c, alpha=0.2, lw=0)
        if panel and panel_value is not None:
            ax.set_title(f"{PANEL_NAMES.get(panel, panel)}: {panel_value}")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        if ylim is not None:
            ax.set_ylim(*ylim)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if not curves:
        axes[0][0].text(0.5, 0.5, "no runs logged this metric", ha="center", va="center",
                        transform=axes[0][0].transAxes)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def coverage_curves(runs: Sequence, key: str = "coverage", *, client, by: Sequence[str] = ("method",),
                    panel: str | None = "env", title: str | None = None):
    """Coverage vs environment steps (``transitions_explored`` vs episodes on the chain), one panel per env."""
    curves = collect(runs, key, client=client, by=by, panel=panel)
    xlabel = "episode" if key in EPISODE_KEYS else "environment steps"
    return figure(curves, by=by, panel=panel, title=title, xlabel=xlabel, ylabel=key.replace("_", " "),
                  ylim=(0, 1.02))


def return_curves(runs: Sequence, key: str = "eval/return", *, client,
                  by: Sequence[str] = ("method", "transfer.warmup"), panel: str | None = "transfer.agent.name",
                  title: str | None = None):
    """``eval/return`` vs environment steps of transfer runs, one panel per task agent's SAC set."""
    curves = collect(runs, key, client=client, by=by, panel=panel)
    return figure(curves, by=by, panel=panel, title=title, xlabel="environment steps", ylabel="evaluation return")


def to_csv(curves: dict[str | None, dict[tuple, Curve]], by: Sequence[str] = ("method",)) -> str:
    """The aggregated curves as long-form CSV: panel, label, step, mean, std, n."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["panel", "label", "step", "mean", "std", "n"])
    for panel_value, series in curves.items():
        for values, c in series.items():
            for s, m, sd, k in zip(c.steps, c.mean, c.std, c.n, strict=True):
                writer.writerow([panel_value, label(by, values), f"{s:g}", f"{m:.6g}",
                                 "" if np.isnan(sd) else f"{sd:.6g}", int(k)])
    return buf.getvalue()


def save(fig, path: str | Path, dpi: int = 130) -> Path:
    """Write ``fig`` as PNG (making the folder) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def runs_with(runs: Sequence, key: str) -> list:
    """The runs whose latest metrics include ``key``."""
    return [r for r in runs if key in r.data.metrics]

