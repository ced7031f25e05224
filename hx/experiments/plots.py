"""Figures logged as run artifacts."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm


def coverage_figure(curves: dict[str, list[float]], title: str, xlabel: str = "episode", x=None,
                    ylabel: str = "fraction", ylim: tuple[float, float] | None = (0, 1.02)):
    """Curves against episodes 1, 2, ... (or the given x, e.g. env steps), one line each: coverage
    fractions by default; pass ``ylabel`` and ``ylim=None`` for other values (returns)."""
    fig, ax = plt.subplots(figsize=(5, 3.2))
    for label, values in curves.items():
        xs = range(1, len(values) + 1) if x is None else x
        ax.plot(xs, values, marker="o" if len(values) <= 60 else None, markersize=3, label=label)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    return fig


def visits_figure(counts, title: str):
    """Heatmap of how often each (state, action) pair was tried: counts (N, A), log colour scale."""
    counts = np.asarray(counts)
    fig, ax = plt.subplots(figsize=(max(5, counts.shape[0] / 6), 1.2 + 0.4 * counts.shape[1]))
    shown = np.ma.masked_equal(counts.T, 0)  # untried pairs stay blank
    image = ax.imshow(shown, aspect="auto", cmap="viridis", norm=LogNorm(vmin=1, vmax=max(2, counts.max())))
    ax.set_xlabel("state")
    ax.set_ylabel("action")
    ax.set_yticks(range(counts.shape[1]))
    ax.set_title(title)
    fig.colorbar(image, ax=ax, label="times tried", pad=0.01)
    fig.tight_layout()
    return fig


def grid_figure(counts, axes: tuple[str, ...], title: str, extent=None):
    """Visit counts of a coverage metric's bins: a heatmap for a 2-D grid, bars for a 1-D one.

    A grid of more dimensions is shown summed over all but its first two.
    """
    counts = np.asarray(counts)
    if counts.ndim > 2:
        counts = counts.reshape(counts.shape[0], counts.shape[1], -1).sum(-1)
    fig, ax = plt.subplots(figsize=(5, 4) if counts.ndim == 2 else (5, 3))
    if counts.ndim == 2:
        shown = np.ma.masked_equal(counts.T, 0)  # (y, x): unvisited bins stay blank
        image = ax.imshow(shown, origin="lower", aspect="auto", cmap="viridis", extent=extent,
                          norm=LogNorm(vmin=1, vmax=max(2, counts.max())))
        fig.colorbar(image, ax=ax, label="visits", pad=0.01)
        ax.set_ylabel(axes[1] if len(axes) > 1 else "")
    else:
        flat = counts.reshape(-1)
        ax.bar(range(flat.shape[0]), flat)
        ax.set_yscale("symlog")
        ax.set_ylabel("visits")
    ax.set_xlabel(axes[0] if axes else "bin")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def positions_figure(xy, title: str, layout=None):
    """Where the agent went: a 2-D histogram of positions (N, 2), over the walls of ``layout``."""
    xy = np.asarray(xy)
    fig, ax = plt.subplots(figsize=(4.5, 4.2))
    extent = None
    if layout is not None:
        walls, extent = layout
        ax.imshow(walls, cmap="Greys", vmin=0, vmax=1.5, extent=extent, origin="upper", alpha=0.6)
    span = None if extent is None else [[extent[0], extent[1]], [extent[2], extent[3]]]
    counts, xe, ye = np.histogram2d(xy[:, 0], xy[:, 1], bins=60, range=span)
    shown = np.ma.masked_equal(counts.T, 0)
    image = ax.imshow(shown, origin="lower", cmap="viridis", extent=(xe[0], xe[-1], ye[0], ye[-1]),
                      norm=LogNorm(vmin=1, vmax=max(2, counts.max())))
    fig.colorbar(image, ax=ax, label="steps", pad=0.01)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title)
    fig.tight_layout()
    return fig


def save_figure(fig, path) -> None:
    """Write a figure to `path` and free it."""
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
