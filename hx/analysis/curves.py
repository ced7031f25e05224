"""Curves in the style of the supplement's figures: per method the mean over seeds as a line, +- one
(sample) std shaded, one colour per method, environment steps on x (episodes for the chain).

:func:`collect` reads the runs' metric histories and aggregates them per panel and label
(:func:`hx.analysis.aggregate.mean_curve`); :func:`figure` draws them; :func:`coverage_curves` and
:func:`return_curves` do both. A label's runs never differ in a setting: runs of one label that
differ in an override other than the seed (hx.analysis.settings) are curves of their own, labelled
by it (``disagreement reward.space=output``), or split by the settings ``setting_keys`` names.
"""
from __future__ import annotations

import csv
import io
import zlib
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hx.analysis import paper, settings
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
    """``ours``, ``ours (warm-up)``, ``disagreement reward.space=output``: the values of ``by`` (a
    warm-up flag reads as "(warm-up)"), then the setting's label where :func:`collect` added one."""
    parts = []
    for key, value in zip(by, values[:len(by)], strict=True):
        if key.endswith("warmup"):
            if as_bool(value):
                parts.append("(warm-up)")
        else:
            parts.append(str(value))
    parts += [str(v) for v in values[len(by):] if v]
    return " ".join(parts)


def collect(runs: Sequence, key: str, *, client, by: Sequence[str] = ("method",), panel: str | None = "env",
            hold_last: bool | None = None,
            setting_keys: Sequence[str] | None = None) -> dict[str | None, dict[tuple, Curve]]:
    """{panel value: {values of ``by`` + (setting label,): mean +- std curve of ``key``}} over the
    runs that logged ``key``.

    The runs of one panel and one value of ``by`` are split by every setting that differs among them
    (hx.analysis.settings.split), or by ``setting_keys`` when given; the setting's label ("" when
    there is one setting) ends each key. ``hold_last`` (default: for coverage keys) keeps a run that
    stopped early at its last value.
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
        for values, by_runs in group(panel_runs, by).items():
            for setting, rs in settings.split(by_runs, setting_keys).items():
                curve = mean_curve([histories[r.info.run_id] for r in rs], grid=grid, hold_last=hold,
                                   max_points=MAX_POINTS)
                if curve.steps.size and curve.n.max() > 0:
                    curves[(*values, setting.label)] = curve
        if curves:
            ordered = sorted(curves, key=lambda v: (method_sort_key(v[0]), tuple(str(x) for x in v[1:])))
            out[panel_value] = {v: curves[v] for v in ordered}
    return out


def _style(by: Sequence[str], values: tuple, styles: dict[str, str]) -> str:
    """A warm-up flag (the second of ``by``): solid with, dashed without; else one line style per
    distinct rest of the label (the second of ``by``, the setting)."""
    if len(by) > 1 and by[1].endswith("warmup"):
        return "-" if as_bool(values[1]) else "--"
    rest = " ".join(str(v) for v in values[1:] if v)
    return styles.setdefault(rest, LINESTYLES[len(styles) % len(LINESTYLES)])


def _top(series: dict[tuple, Curve]) -> float | None:
    """An axis' top above the highest mean + std of ``series`` (8% headroom); None when all are <= 0."""
    highs = [float(np.nanmax(np.fmax(c.mean, c.mean + np.nan_to_num(c.std)))) for c in series.values()]
    high = max(highs, default=0.0)
    return high * 1.08 if high > 0 else None


def figure(curves: dict[str | None, dict[tuple, Curve]], *, by: Sequence[str] = ("method",),
           panel: str | None = "env", title: str | None = None, xlabel: str = "environment steps",
           ylabel: str = "", ylim: tuple[float | None, float | None] | None = None):
    """One panel per panel value: a mean line per label, +- one std shaded; colour by the first of
    ``by`` (the method), line style by the rest (e.g. warm-up: solid, none: dashed; or the setting).
    ``ylim``: the y-axis' (bottom, top); a top of None ends the axis 8% above the highest curve."""
    n = max(1, len(curves))
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 3.6), squeeze=False)
    for ax, (panel_value, series) in zip(axes[0], curves.items(), strict=False):  # no curves: one empty panel
        styles: dict[str, str] = {}
        for values, curve in series.items():
            style = _style(by, values, styles)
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
            ax.set_ylim(bottom=ylim[0], top=ylim[1] if ylim[1] is not None else _top(series))
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    if not curves:
        axes[0][0].text(0.5, 0.5, "no runs logged this metric", ha="center", va="center",
                        transform=axes[0][0].transAxes)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


# Coverage is a fraction: the axis starts at 0 and ends a little above the highest curve, so that a smoke
# run's 3% is not drawn flat at the foot of a 0-1 axis.
COVERAGE_YLIM = (0.0, None)


def draw(curves: dict[str | None, dict[tuple, Curve]], key: str, *, by: Sequence[str] = ("method",),
         panel: str | None = "env", title: str | None = None):
    """The figure of ``collect``'s curves of metric ``key``: coverage (from 0, ending where the curves
    do) vs environment steps (episodes on the chain), or ``eval/return`` vs environment steps."""
    if key in COVERAGE_KEYS:
        xlabel = "episode" if key in EPISODE_KEYS else "environment steps"
        return figure(curves, by=by, panel=panel, title=title, xlabel=xlabel, ylabel=key.replace("_", " "),
                      ylim=COVERAGE_YLIM)
    ylabel = "evaluation return" if key == "eval/return" else key
    return figure(curves, by=by, panel=panel, title=title, xlabel="environment steps", ylabel=ylabel)


def coverage_curves(runs: Sequence, key: str = "coverage", *, client, by: Sequence[str] = ("method",),
                    panel: str | None = "env", title: str | None = None, setting_keys: Sequence[str] | None = None):
    """Coverage vs environment steps (``transitions_explored`` vs episodes on the chain), one panel per env."""
    curves = collect(runs, key, client=client, by=by, panel=panel, setting_keys=setting_keys)
    return draw(curves, key, by=by, panel=panel, title=title)


def return_curves(runs: Sequence, key: str = "eval/return", *, client,
                  by: Sequence[str] = ("method", "transfer.warmup"), panel: str | None = "transfer.agent.name",
                  title: str | None = None, setting_keys: Sequence[str] | None = None):
    """``eval/return`` vs environment steps of transfer runs, one panel per task agent's SAC set."""
    curves = collect(runs, key, client=client, by=by, panel=panel, setting_keys=setting_keys)
    return draw(curves, key, by=by, panel=panel, title=title)


def groups_text(curves: dict[str | None, dict[tuple, Curve]], by: Sequence[str] = ("method",),
                panel: str | None = "env") -> list[str]:
    """One line per panel: each curve's label and its number of runs, ``acrobot: disagreement
    reward.space=next_state (n=1), disagreement reward.space=output (n=1)``."""
    name = PANEL_NAMES.get(panel, panel) if panel else None
    return [f"{f'{name} {value}: ' if name and value is not None else ''}"
            + ", ".join(f"{label(by, values)} (n={int(c.n.max())})" for values, c in series.items())
            for value, series in curves.items()]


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

