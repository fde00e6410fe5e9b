"""`summary.png`: mean and 95 % CI over seeds per grid combination (matplotlib, Agg canvas).

The sweep's one matplotlib module besides formation/report.py (imported lazily by the runner).
Two panels: the windowed 3x3 share and the stabilisation step, each the mean over followers;
error bars are the t-based 95 % intervals of formation.sweep.stats. With a single numeric (finite) grid
key the x axis is that key's value, otherwise one evenly spaced tick per combination.
"""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from formation.sweep.aggregate import GroupSummary
from formation.sweep.spec import Sweep
from formation.sweep.stats import MeanCI

DPI = 150
"""Resolution of summary.png."""


def x_positions(sweep: Sweep, summaries: list[GroupSummary]) -> tuple[list[float], list[str], str]:
    """x values, tick labels and axis label for the combinations."""
    keys = list(sweep.grid)
    numeric = len(keys) == 1 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in sweep.grid[keys[0]])
    if numeric:
        values = [float(s.overrides[keys[0]]) for s in summaries]
        return values, [f"{v:g}" for v in values], keys[0]
    return [float(i) for i in range(len(summaries))], [s.group for s in summaries], "combination"


def _errorbar(ax, xs: list[float], cis: list[MeanCI], scale: float, color: str) -> None:
    shown = [(x, ci) for x, ci in zip(xs, cis) if ci.n > 0]
    if not shown:
        return
    ys = [ci.mean * scale for _, ci in shown]
    errors = [0.0 if math.isnan(ci.half_width) else ci.half_width * scale for _, ci in shown]
    ax.errorbar([x for x, _ in shown], ys, yerr=errors, fmt="o-", color=color, capsize=4)


def summary_figure(sweep: Sweep, summaries: list[GroupSummary]) -> Figure:
    xs, labels, xlabel = x_positions(sweep, summaries)
    figure = Figure(figsize=(9, 3.8), layout="constrained")
    share_ax, stable_ax = figure.subplots(1, 2, sharex=True)  # the x range holds even with nothing stabilised
    _errorbar(share_ax, xs, [s.share_3x3 for s in summaries], 100, "tab:blue")
    share_ax.set_ylabel("3x3 share over the window (%)")
    _errorbar(stable_ax, xs, [s.stabilisation_step for s in summaries], 1, "tab:green")
    stable_ax.set_ylabel("stabilisation step")
    if not any(s.stabilisation_step.n for s in summaries):
        stable_ax.text(0.5, 0.5, "no seed stabilised\n(3x3 share over run.stabilisation_window\nnever stayed >= 95 %)",
                       transform=stable_ax.transAxes, ha="center", va="center", color="0.4")
    for x, s in zip(xs, summaries):
        stable_ax.annotate(f"{s.stabilisation_step.n}/{s.ok}", (x, 0), xycoords=("data", "axes fraction"),
                           xytext=(0, 3), textcoords="offset points", ha="center", fontsize=8, color="0.4")
    span = max(xs) - min(xs)
    pad = 0.08 * span if span > 0 else 0.5
    share_ax.set_xlim(min(xs) - pad, max(xs) + pad)  # every combination, even those with no finished seed
    for ax in (share_ax, stable_ax):
        ax.set_xticks(xs, labels, rotation=0 if len(labels) < 6 else 45)
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
    seeds = len(sweep.seeds)
    figure.suptitle(f"{sweep.name}: mean over followers, 95 % t-interval over {seeds} seed{'s' * (seeds != 1)}"
                    " (stabilised seeds / finished below)", fontsize=10)
    return figure


def draw_summary(sweep: Sweep, summaries: list[GroupSummary], path: str | Path) -> Path:
    """Write summary.png; returns its path."""
    path = Path(path)
    figure = summary_figure(sweep, summaries)
    FigureCanvasAgg(figure)
    tmp = path.with_suffix(".tmp.png")
    figure.savefig(tmp, dpi=DPI)
    tmp.replace(path)
    return path
