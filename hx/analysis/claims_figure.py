"""One figure per claim for the claims page: the claim's metric over steps, mean +- std over seeds."""
from __future__ import annotations

from collections import Counter

import numpy as np

from hx.analysis.equivalence import commit_words
from hx.analysis.verdicts import Verdict

# One colour per method, the same in every figure.
COLOURS = {"ours": "#1f77b4", "max": "#ff7f0e", "disagreement": "#2ca02c", "disagreement_diff": "#d62728",
           "icm": "#9467bd", "rnd": "#8c564b", "rnd_bonus": "#8c564b", "psne": "#e377c2", "sac": "#7f7f7f",
           "random": "#bcbd22"}
STYLES = ("-", "--", ":", "-.")


def figure(verdict: Verdict):
    """The claim's metric over steps: mean +- std shaded over seeds, one colour per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    claim = verdict.claim
    fig, ax = plt.subplots(figsize=(6, 3.8))
    used: Counter = Counter()
    for series in claim.series:
        runs = verdict.runs[series.label]
        if not runs:
            continue
        curves = [r.curve(claim.metric) for r in runs]
        grid = np.unique(np.concatenate([np.asarray(s, dtype=float) for s, _ in curves]))  # (T,)
        values = np.stack([np.interp(grid, s, v) for s, v in curves])  # (seeds, T)
        mean, std = values.mean(0), values.std(0, ddof=1) if len(runs) > 1 else np.zeros(grid.size)
        colour = COLOURS.get(series.method, "#17becf")
        style = STYLES[used[series.method] % len(STYLES)]
        used[series.method] += 1
        ax.plot(grid, mean, style, color=colour, label=f"{series.label} (n={len(runs)})")
        low, high = mean - std, mean + std
        if claim.statistic in ("auc", "reach"):  # the metric has a range: coverage in [0, maximum]
            low, high = np.clip(low, 0, claim.maximum), np.clip(high, 0, claim.maximum)
        ax.fill_between(grid, low, high, color=colour, alpha=0.2, linewidth=0)
    every_run = [r for runs in verdict.runs.values() for r in runs]
    ax.set_xlabel(claim.xlabel)
    ax.set_ylabel(claim.metric)
    ax.set_title(f"{claim.id} ({claim.source})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.text(
        0.01,
        0.01,
        f"env={claim.env} scale={claim.scale}; commit {commit_words(every_run)}; mean +- std over seeds",
        fontsize=6,
        color="#555555",
    )
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig
