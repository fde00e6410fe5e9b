"""Learning curves of a buzz-wire run (thesis Figs 5.1/5.3): the only buzzwire module using matplotlib.

`draw_curves(metrics, path)` draws two panels against training env steps: the mean episode
length and the mean return with its min-max band, each for the training episodes of every
validation interval and for the greedy validation; a dashed line marks the kept weights' step.
Agg canvas only (no display needed).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def curve(rows: list[dict[str, Any]], key: str) -> tuple[np.ndarray, np.ndarray]:
    """(steps, values) of ``key`` over summary rows that have episodes."""
    kept = [row for row in rows if row.get("episodes", 0) > 0]
    return np.array([row["step"] for row in kept], dtype=float), np.array([row[key] for row in kept], dtype=float)


def draw_curves(metrics: dict[str, Any], path: str | Path) -> None:
    """Write the episode-length and return curves of ``metrics`` (train.py's dict) to a PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 4), layout="constrained")
    FigureCanvasAgg(figure)
    length_axes, return_axes = figure.subplots(1, 2)
    for rows, label, colour in ((metrics["training"], "training", "tab:blue"), (metrics["validation"], "validation", "tab:orange")):
        steps, mean_length = curve(rows, "mean_length")
        length_axes.plot(steps, mean_length, marker="o", color=colour, label=label)
        steps, mean_return = curve(rows, "mean_return")
        _, low = curve(rows, "min_return")
        _, high = curve(rows, "max_return")
        return_axes.plot(steps, mean_return, marker="o", color=colour, label=f"{label} mean")
        return_axes.fill_between(steps, low, high, color=colour, alpha=0.2, label=f"{label} min-max")
    length_axes.set(xlabel="training env steps", ylabel="mean episode length (steps)", title="Episode length")
    return_axes.set(xlabel="training env steps", ylabel="return", title="Return (mean, min-max)")
    for axes in (length_axes, return_axes):
        if metrics.get("kept_step") is not None:
            axes.axvline(metrics["kept_step"], color="grey", linestyle="--", linewidth=1, label="kept weights")
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    figure.savefig(str(path), dpi=100)
