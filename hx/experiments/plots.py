"""Figures logged as run artifacts."""
from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def coverage_figure(curves: dict[str, list[float]], title: str, xlabel: str = "episode"):
    """Coverage fractions against episodes (or steps), one line per curve."""
    fig, ax = plt.subplots(figsize=(5, 3.2))
    for label, values in curves.items():
        ax.plot(range(1, len(values) + 1), values, marker="o", markersize=3, label=label)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    return fig


def save_figure(fig, path) -> None:
    """Write a figure to `path` and free it."""
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
