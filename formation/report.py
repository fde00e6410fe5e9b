"""Figures of a formation run: `heatmaps.png` and `curves.png` (the only module importing matplotlib).

Figures are drawn on `matplotlib.figure.Figure` with the Agg canvas: no pyplot, no global
backend switch, no display. Both drawing functions return the path they wrote.

`draw_heatmaps` draws the tiles as an **even grid** (like the poster's Fig. 4): every tile has
the same size on screen and the tick labels give the real (uneven, log-spaced) tile edges.
"""

from __future__ import annotations

import io
import math
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter

if TYPE_CHECKING:
    from formation.sweep.aggregate import GroupSummary
    from formation.sweep.spec import Sweep
    from formation.sweep.stats import MeanCI

SHARE_FLOOR = 1e-4
"""Share at the bottom of the heatmap colour scale (1.0 is the top); smaller shares get the bottom colour."""
POSTER_SHARE_3X3 = 0.987
"""The poster's 3x3-block share after ~1.3 M steps, drawn as a reference line on the share curve."""
FOLLOWER_COLORS = ("tab:blue", "tab:green", "tab:purple", "tab:cyan", "tab:brown", "tab:pink")
"""Per-follower line colours, cycled (the same hues as the rerun recording)."""
CURVE_METRICS = ("reward", "abs_distance_error", "abs_angular_error", "share_3x3")
"""Per-follower series `draw_curves` plots, one panel each (see its docstring)."""
DPI = 150
"""Resolution of the written PNGs."""


# --------------------------------------------------------------------------- pure helpers


def cell_shares(visits: np.ndarray) -> np.ndarray:
    """Share of all visits in each cell (all zeros if nothing was visited)."""
    visits = np.asarray(visits, dtype=np.float64)
    total = visits.sum()
    return visits / total if total > 0 else np.zeros_like(visits)


def format_percent(share: float) -> str:
    """Cell label of a visited cell: "74.2", "<0.1" below 0.1 %, "100" for (almost) all."""
    percent = 100.0 * share
    if percent < 0.1:
        return "<0.1"
    if percent >= 99.95:
        return "100"
    return f"{percent:.1f}"


def cell_labels(visits: np.ndarray) -> np.ndarray:
    """(n_d, n_a) strings: each visited cell's % of all visits, "" where never visited."""
    visits = np.asarray(visits)
    shares = cell_shares(visits)
    labels = np.full(visits.shape, "", dtype=object)
    for index in zip(*np.nonzero(visits > 0)):
        labels[index] = format_percent(float(shares[index]))
    return labels


def format_edge(value: float) -> str:
    """Tick label of a tile edge: at most one decimal, no trailing ".0", no "-0"."""
    text = f"{value:.1f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def edge_ticks(edges: np.ndarray, n_tiles: int, scale: float) -> tuple[np.ndarray, list[str]]:
    """Even-grid tick positions and labels for `n_tiles` tiles.

    `edges` are either all n + 1 edges (outer ones included) or the n - 1 inner edges, in SI
    units; `scale` converts them to the plotted unit (100 for cm, 180/pi for degrees).
    """
    edges = np.asarray(edges, dtype=np.float64)
    if len(edges) == n_tiles + 1:
        positions = np.arange(n_tiles + 1)
    elif len(edges) == n_tiles - 1:
        positions = np.arange(1, n_tiles)
    else:
        raise ValueError(f"{len(edges)} edges do not fit {n_tiles} tiles (need {n_tiles + 1} or {n_tiles - 1})")
    return positions, [format_edge(v * scale) for v in edges]


def moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last `window` samples (fewer at the start); NaNs are skipped."""
    values = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(values)
    total = np.cumsum(np.where(finite, values, 0.0))
    count = np.cumsum(finite)
    window = max(int(window), 1)
    total[window:] = total[window:] - total[:-window].copy()
    count[window:] = count[window:] - count[:-window].copy()
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def _natural_key(text: str) -> list:
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", text)]


def _save(figure: Figure, path: str | Path) -> Path:
    """Render to PNG in memory, then write it atomically (a crash never leaves a torn image)."""
    from formation import atomic

    FigureCanvasAgg(figure)
    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=DPI, format="png")
    return atomic.write_bytes(path, buffer.getvalue())


# --------------------------------------------------------------------------- heatmaps


def draw_heatmaps(
    visits: dict[str, np.ndarray],
    distance_edges: np.ndarray,
    angle_edges: np.ndarray,
    path: str | Path,
    *,
    title: str | None = None,
) -> Path:
    """Write `heatmap_figure(...)` as a PNG to `path` and return the path."""
    return _save(heatmap_figure(visits, distance_edges, angle_edges, title=title), path)


def heatmap_figure(
    visits: dict[str, np.ndarray],
    distance_edges: np.ndarray,
    angle_edges: np.ndarray,
    *,
    title: str | None = None,
) -> Figure:
    """One panel per follower: its state-visit distribution on a log colour scale (poster Fig. 4).

    `visits[agent]` is a (n_distance, n_angle) count array; `distance_edges` (m) and
    `angle_edges` (rad) are the tile edges (n + 1 with the outer ones, or the n - 1 inner ones).
    x = distance error (cm), y = angular error (deg, positive = robot in front to the left).
    Visited cells are labelled with their %; never-visited cells stay white; the optimal
    (central) cell and its 3x3 block are outlined.
    """
    agents = sorted(visits, key=_natural_key)
    if not agents:
        raise ValueError("no follower visits to draw")
    n_cols = min(len(agents), 4)
    n_rows = math.ceil(len(agents) / n_cols)
    figure = Figure(figsize=(3.3 * n_cols + 1.1, 3.5 * n_rows + (0.45 if title else 0.1)), layout="constrained")
    axes = figure.subplots(n_rows, n_cols, squeeze=False)
    cmap = colormaps["turbo"].with_extremes(bad="white", under=colormaps["turbo"](0.0))
    norm = LogNorm(vmin=SHARE_FLOOR, vmax=1.0)
    mesh = None
    for ax, agent in zip(axes.flat, agents):
        mesh = _heatmap_panel(ax, agent, np.asarray(visits[agent]), distance_edges, angle_edges, cmap, norm)
    for ax in list(axes.flat)[len(agents) :]:
        ax.set_visible(False)
    colorbar = figure.colorbar(mesh, ax=axes, shrink=0.85 if n_rows == 1 else 0.6, pad=0.02, aspect=25)
    colorbar.set_ticks([1e-4, 1e-3, 1e-2, 1e-1, 1.0], labels=["0.01 %", "0.1 %", "1 %", "10 %", "100 %"])
    colorbar.set_label("share of steps (log scale; white = never visited)", fontsize=9)
    colorbar.ax.tick_params(labelsize=8)
    if title:
        figure.suptitle(title, fontsize=12)
    return figure


def _heatmap_panel(ax, agent, visits, distance_edges, angle_edges, cmap, norm):
    n_d, n_a = visits.shape
    shares = cell_shares(visits)
    masked = np.ma.masked_where(visits.T <= 0, shares.T)  # rows = angle, columns = distance
    mesh = ax.pcolormesh(
        np.arange(n_d + 1), np.arange(n_a + 1), masked, cmap=cmap, norm=norm, edgecolors="0.88", linewidth=0.4
    )
    font = min(8.0, 62.0 / max(n_d, n_a))
    for (i_d, i_a), text in np.ndenumerate(cell_labels(visits)):
        if text:
            r, g, b, _ = cmap(norm(max(shares[i_d, i_a], SHARE_FLOOR)))
            dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
            ax.text(i_d + 0.5, i_a + 0.5, text, ha="center", va="center", fontsize=font, color="white" if dark else "black")
    c_d, c_a = n_d // 2, n_a // 2
    ax.add_patch(Rectangle((c_d - 1, c_a - 1), 3, 3, fill=False, edgecolor="black", linewidth=1.2, linestyle=(0, (4, 2))))
    ax.add_patch(Rectangle((c_d, c_a), 1, 1, fill=False, edgecolor="black", linewidth=2.0))
    x_pos, x_labels = edge_ticks(distance_edges, n_d, 100.0)
    y_pos, y_labels = edge_ticks(angle_edges, n_a, 180.0 / math.pi)
    ax.set_xticks(x_pos, x_labels, fontsize=7)
    ax.set_yticks(y_pos, y_labels, fontsize=7)
    ax.set_xlim(0, n_d)
    ax.set_ylim(0, n_a)
    ax.set_aspect("equal")
    ax.set_xlabel("distance error (cm)", fontsize=9)
    ax.set_ylabel("angular error (deg)", fontsize=9)
    mask = np.zeros_like(visits, dtype=bool)
    mask[max(c_d - 1, 0) : c_d + 2, max(c_a - 1, 0) : c_a + 2] = True
    optimal, block = (format_percent(v) if v > 0 else "0" for v in (shares[c_d, c_a], shares[mask].sum()))
    ax.set_title(f"{agent}\noptimal cell {optimal} %   3×3 block {block} %", fontsize=9)
    return mesh


# --------------------------------------------------------------------------- learning curves


def _steps_formatter(value: float, _position: int) -> str:
    for limit, suffix in ((1e6, "M"), (1e3, "k")):
        if abs(value) >= limit:
            return f"{value / limit:g}{suffix}"
    return f"{value:g}"


def draw_curves(series: dict[str, np.ndarray], path: str | Path, *, smooth: int | None = None) -> Path:
    """Write `curves_figure(series, smooth=smooth)` as a PNG to `path` and return the path."""
    return _save(curves_figure(series, smooth=smooth), path)


def curves_figure(series: dict[str, np.ndarray], *, smooth: int | None = None) -> Figure:
    """Learning curves per follower: reward, |distance error|, |angular error|, 3x3 share.

    Expected keys of `series` (1-D arrays of equal length, one sample per metrics chunk, as
    `formation.metrics.MetricsTracker.samples` holds them):
      `steps` (env step of each sample; without it the sample index is used),
      `<agent>/reward` (mean reward of the chunk),
      `<agent>/abs_distance_error` (mean |distance error|, m; plotted in cm),
      `<agent>/abs_angular_error` (mean |angular error|, rad; plotted in degrees),
      `<agent>/share_3x3` (windowed share in the 3x3 block, 0..1; plotted in %),
      optional `<agent>/share_optimal_cell` (0..1, dotted on the share panel).
    Missing keys leave their curve out (a panel without data says so); other keys are ignored.
    Reward and errors are drawn raw (faint) and as a trailing mean over `smooth` samples
    (default: 1/50 of the run).
    """
    agents = sorted(
        {key.rsplit("/", 1)[0] for key in series if "/" in key and key.rsplit("/", 1)[1] in CURVE_METRICS + ("share_optimal_cell",)},
        key=_natural_key,
    )
    steps = np.asarray(series["steps"], dtype=np.float64) if "steps" in series else None
    figure = Figure(figsize=(11.0, 7.0), layout="constrained")
    axes = figure.subplots(2, 2, sharex=True).flat
    panels = {
        "reward": (axes[0], "reward (mean per step)", 1.0, True),
        "abs_distance_error": (axes[1], "|distance error| (cm)", 100.0, True),
        "abs_angular_error": (axes[2], "|angular error| (deg)", 180.0 / math.pi, True),
        "share_3x3": (axes[3], "share in 3×3 block (%)", 100.0, False),
    }
    for ax, label, _, _ in panels.values():
        ax.set_ylabel(label, fontsize=9)
        ax.grid(True, color="0.9", linewidth=0.6)
        ax.xaxis.set_major_formatter(FuncFormatter(_steps_formatter))
        ax.tick_params(labelsize=8)
    for ax in (axes[2], axes[3]):
        ax.set_xlabel("env step" if steps is not None else "sample", fontsize=9)
    drawn = {metric: False for metric in panels}
    for index, agent in enumerate(agents):
        color = FOLLOWER_COLORS[index % len(FOLLOWER_COLORS)]
        for metric, (ax, _, scale, smoothed) in panels.items():
            values = series.get(f"{agent}/{metric}")
            if values is None or len(values) == 0:
                continue
            x, y = _aligned(steps, np.asarray(values, dtype=np.float64) * scale)
            if smoothed:
                window = smooth or max(1, len(y) // 50)
                ax.plot(x, y, color=color, alpha=0.25, linewidth=0.7)
                ax.plot(x, moving_average(y, window), color=color, linewidth=1.6, label=agent)
            else:
                ax.plot(x, y, color=color, linewidth=1.6, label=agent)
            drawn[metric] = True
        optimal = series.get(f"{agent}/share_optimal_cell")
        if optimal is not None and len(optimal):
            x, y = _aligned(steps, 100.0 * np.asarray(optimal, dtype=np.float64))
            axes[3].plot(x, y, color=color, linewidth=1.1, linestyle=":")
            drawn["share_3x3"] = True
    share_ax = axes[3]
    poster = share_ax.axhline(100 * POSTER_SHARE_3X3, color="0.4", linewidth=0.9, linestyle="--", label="poster: 98.7 %")
    share_ax.legend(handles=[poster], loc="lower right", fontsize=8, frameon=False)
    share_ax.set_ylim(0, 101)
    for metric, (ax, _, _, _) in panels.items():
        if not drawn[metric]:
            ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center", color="0.5")
    if agents:
        handles = [
            Line2D([], [], color=FOLLOWER_COLORS[i % len(FOLLOWER_COLORS)], linewidth=1.6, label=agent)
            for i, agent in enumerate(agents)
        ]
        figure.legend(handles=handles, loc="outside upper center", ncols=min(len(agents), 6), fontsize=9, frameon=False)
    return figure


def _aligned(steps: np.ndarray | None, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y of equal length (a longer steps or values array is cut to the shorter)."""
    if steps is None:
        return np.arange(len(values), dtype=np.float64), values
    n = min(len(steps), len(values))
    return steps[:n], values[:n]


# --------------------------------------------------------------------------- run folders


def draw_run_figures(run_dir: str | Path, *, section: str = "window") -> list[Path]:
    """Redraw `heatmaps.png` and `curves.png` of a run folder from its metrics.json and curves.npz."""
    run_dir = Path(run_dir)
    scenario, metrics, series = read_run_outputs(run_dir)  # everything is checked before anything is drawn
    coder = scenario.profile().state_coder()
    visits = {agent: np.asarray(data[section]["visits"]) for agent, data in metrics["followers"].items()}
    steps = metrics[f"{section}_steps"] if f"{section}_steps" in metrics else metrics["steps"]
    title = f"{scenario.name}: state visits, last {steps:,} steps ({scenario.state.source} state, {scenario.learner.profile} profile)"
    heatmaps = draw_heatmaps(visits, coder.first.edges, coder.second.edges, run_dir / "heatmaps.png", title=title)
    curves = draw_curves(series, run_dir / "curves.png")
    return [heatmaps, curves]


class RunOutputError(ValueError):
    """A run folder's scenario.yaml, metrics.json or curves.npz is missing, damaged or foreign."""


def read_run_outputs(run_dir: str | Path) -> tuple:
    """(scenario, metrics, curve series) of a finished run folder, checked; RunOutputError otherwise."""
    from formation.safeload import UnreadableFile, read_json, read_npz
    from formation.scenario import load_scenario
    from formation.yamlconfig import ConfigError

    run_dir = Path(run_dir)
    try:
        scenario = load_scenario(run_dir / "scenario.yaml")
        metrics = read_json(run_dir / "metrics.json")
        series = read_npz(run_dir / "curves.npz")
    except (ConfigError, UnreadableFile) as error:
        raise RunOutputError(str(error)) from None
    profile = scenario.profile()
    shape = [profile.n_distance, profile.n_angle]
    agents = [f"follower_{i}" for i in range(1, scenario.followers.count + 1)]
    followers = metrics.get("followers") if isinstance(metrics, dict) else None
    if not isinstance(followers, dict) or sorted(followers) != sorted(agents) or not isinstance(metrics.get("steps"), int):
        raise RunOutputError(f"{run_dir / 'metrics.json'}: not the metrics of this run's scenario (expected steps and followers {', '.join(agents)})")
    for agent, data in followers.items():
        try:
            ok = all(list(np.shape(data[section]["visits"])) == shape for section in ("window", "all"))
        except (KeyError, TypeError, ValueError):
            ok = False
        if not ok:
            raise RunOutputError(f"{run_dir / 'metrics.json'}: followers.{agent} has no {shape[0]}x{shape[1]} window/all visits")
    if "steps" not in series or any(series[key].ndim != 1 or series[key].dtype.kind not in "iuf" for key in series):
        raise RunOutputError(f"{run_dir / 'curves.npz'}: not the curves of a formation run (1-D numeric series with 'steps')")
    return scenario, metrics, series


def draw_robustness(rows: list[dict], path: str | Path, *, title: str = "") -> Path:
    """`formation robustness` figure: one panel per fault, shares and time in band over the levels.

    Left axis: 3x3 share of the sensed state, of the true state, time in band (and the true 3x3
    share after learning under the fault, dashed, if present); right axis: losses. The dotted
    line is the fault-free baseline's true 3x3 share.
    """
    baseline = next(row for row in rows if row["fault"] == "none")
    faults = list(dict.fromkeys(row["fault"] for row in rows if row["fault"] != "none"))
    columns = min(4, max(len(faults), 1))
    lines = max(1, math.ceil(len(faults) / columns))
    figure = Figure(figsize=(3.6 * columns, 3.0 * lines + 0.8), layout="constrained")
    axes = figure.subplots(lines, columns, squeeze=False)
    learned = "learned_share_3x3_true" in baseline
    for ax in axes.flat[len(faults):]:
        ax.set_visible(False)
    for ax, fault in zip(axes.flat, faults):
        picked = [row for row in rows if row["fault"] == fault]
        x = np.arange(len(picked))
        ax.plot(x, [row["share_3x3"] for row in picked], "o-", color="tab:blue", label="3x3 share (sensed)")
        ax.plot(x, [row["share_3x3_true"] for row in picked], "s-", color="tab:green", label="3x3 share (true)")
        ax.plot(x, [row["time_in_band"] for row in picked], "^-", color="tab:orange", label="time in band")
        if learned:
            ax.plot(x, [row["learned_share_3x3_true"] for row in picked], "s--", color="tab:olive", label="3x3 true, after learning")
        ax.axhline(baseline["share_3x3_true"], color="0.5", linestyle=":", linewidth=1)
        ax.set_ylim(0.0, 1.02)
        ax.set_xticks(x, [f"{row['level']:g}" for row in picked])
        ax.set_xlim(-0.5, len(picked) - 0.5)
        ax.set_xlabel(f"{fault} ({picked[0]['unit']})")
        twin = ax.twinx()
        twin.bar(x, [row["losses"] for row in picked], width=0.35, color="tab:red", alpha=0.25, label="losses")
        twin.set_ylim(0.0, max(1.0, max(row["losses"] for row in rows)) * 1.1)
        twin.tick_params(axis="y", labelsize=7, colors="tab:red")
        ax.set_zorder(twin.get_zorder() + 1)
        ax.patch.set_visible(False)
    handles = [Line2D([], [], color=c, marker=m, linestyle=ls, label=label) for c, m, ls, label in (
        ("tab:blue", "o", "-", "3x3 share (sensed)"), ("tab:green", "s", "-", "3x3 share (true)"),
        ("tab:orange", "^", "-", "time in band"), ("0.5", "", ":", "no fault (true 3x3)"))]
    if learned:
        handles.append(Line2D([], [], color="tab:olive", marker="s", linestyle="--", label="true 3x3 after learning"))
    handles.append(Rectangle((0, 0), 1, 1, color="tab:red", alpha=0.25, label="losses (right axis)"))
    figure.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 6), fontsize=8, frameon=False)
    if title:
        figure.suptitle(title, fontsize=10)
    return _save(figure, path)


# --------------------------------------------------------------------------- sweeps
# summary.png of `formation sweep`: mean and 95 % CI over seeds per grid combination. Two panels:
# the windowed 3x3 share and the stabilisation step, each the mean over followers; error bars are
# the t-based 95 % intervals of formation.sweep.stats. With a single numeric (finite) grid key the
# x axis is that key's value, otherwise one evenly spaced tick per combination.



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
