"""formation.report: labels come from the data, PNGs are written and sane."""

import math
import struct

import numpy as np
import pytest

from formation.report import (
    cell_labels,
    cell_shares,
    draw_curves,
    draw_heatmaps,
    heatmap_figure,
    curves_figure,
    edge_ticks,
    format_edge,
    format_percent,
    moving_average,
)

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_size(path) -> tuple[int, int]:
    """Width and height from the IHDR chunk, which must directly follow the signature."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def log_edges(n: int, half_range: float, finest: float) -> np.ndarray:
    """n + 1 edges of an odd log tiling around 0 (architecture.md), g found by bisection."""
    k = (n - 1) // 2
    lo, hi = 1.0 + 1e-9, 10.0
    for _ in range(200):
        g = (lo + hi) / 2
        reach = finest / 2 + finest * sum(g**i for i in range(1, k + 1))
        lo, hi = (g, hi) if reach < half_range else (lo, g)
    inner = finest / 2 + finest * np.cumsum([0.0] + [g**i for i in range(1, k)])
    return np.r_[-half_range, -inner[::-1], inner, half_range]


def test_cell_labels_hand_computed():
    visits = np.array([[742, 0, 1], [250, 7, 0]])  # total 1000
    labels = cell_labels(visits)
    assert labels.tolist() == [["74.2", "", "0.1"], ["25.0", "0.7", ""]]


def test_cell_labels_small_and_full_shares():
    visits = np.zeros((3, 3), dtype=int)
    visits[1, 1] = 99_999
    visits[0, 2] = 1  # 0.001 % -> "<0.1"
    labels = cell_labels(visits)
    assert labels[1, 1] == "100" and labels[0, 2] == "<0.1"
    assert (labels == "").sum() == 7
    assert cell_labels(np.zeros((2, 2))).tolist() == [["", ""], ["", ""]]


@pytest.mark.parametrize(("share", "text"), [(0.742, "74.2"), (0.0009, "<0.1"), (0.001, "0.1"), (0.9996, "100"), (0.5, "50.0")])
def test_format_percent(share, text):
    assert format_percent(share) == text


def test_labels_agree_with_shares_on_random_histograms():
    rng = np.random.default_rng(7)
    visits = rng.integers(0, 50, (9, 9)) * (rng.random((9, 9)) < 0.5)
    labels = cell_labels(visits)
    shares = cell_shares(visits)
    assert shares.sum() == pytest.approx(1.0)
    for (i, j), text in np.ndenumerate(labels):
        if visits[i, j] == 0:
            assert text == ""
        elif text != "<0.1":
            assert float(text) == pytest.approx(100 * visits[i, j] / visits.sum(), abs=0.05)


def test_edge_labels_in_cm_and_degrees():
    assert format_edge(-0.0) == "0" and format_edge(5.96) == "6" and format_edge(-1.84) == "-1.8"
    positions, labels = edge_ticks(np.array([-0.06, -0.005, 0.005, 0.06]), 3, 100.0)
    assert positions.tolist() == [0, 1, 2, 3] and labels == ["-6", "-0.5", "0.5", "6"]
    positions, labels = edge_ticks(np.radians([-3.0, 3.0]), 3, 180 / math.pi)  # inner edges only
    assert positions.tolist() == [1, 2] and labels == ["-3", "3"]
    with pytest.raises(ValueError):
        edge_ticks(np.zeros(5), 9, 1.0)


def test_moving_average_against_a_loop():
    rng = np.random.default_rng(1)
    values = rng.normal(size=40)
    values[[3, 17]] = np.nan
    window = 5
    expected = [np.nanmean(values[max(0, i - window + 1) : i + 1]) for i in range(len(values))]
    np.testing.assert_allclose(moving_average(values, window), expected)


def test_draw_heatmaps_writes_a_sized_png(tmp_path):
    rng = np.random.default_rng(0)
    p = np.full(81, 1e-4)
    p[4 * 9 + 5] = 0.74
    p[[30, 31, 32, 39, 41, 48, 49, 50]] += 0.03
    visits = {f"follower_{i}": rng.multinomial(200_000, p / p.sum()).reshape(9, 9) for i in (2, 1, 10)}
    path = draw_heatmaps(visits, log_edges(9, 0.06, 0.01), log_edges(9, math.pi / 2, math.radians(6)), tmp_path / "h" / "heatmaps.png", title="test")
    assert path == tmp_path / "h" / "heatmaps.png"
    width, height = png_size(path)
    assert 1500 <= width <= 3500 and 400 <= height <= 1200  # three panels in a row plus colour bar
    assert 30_000 < path.stat().st_size < 2_000_000


def test_draw_heatmaps_embedded_grid_with_inner_edges(tmp_path):
    visits = {"follower_1": np.arange(25).reshape(5, 5)}
    path = draw_heatmaps(visits, log_edges(5, 0.06, 0.01)[1:-1], log_edges(5, 1.0, 0.1), tmp_path / "e.png")
    width, height = png_size(path)
    assert width < height * 2 and path.stat().st_size > 10_000


def test_draw_heatmaps_rejects_nothing_and_bad_edges(tmp_path):
    with pytest.raises(ValueError):
        draw_heatmaps({}, np.zeros(10), np.zeros(10), tmp_path / "x.png")
    with pytest.raises(ValueError):
        draw_heatmaps({"follower_1": np.ones((9, 9))}, np.zeros(4), np.zeros(10), tmp_path / "x.png")


def curve_series(n: int = 300) -> dict[str, np.ndarray]:
    steps = np.arange(1, n + 1) * 1000
    series = {"steps": steps}
    for i in (1, 2):
        decay = np.exp(-steps / (1e5 * i))
        series[f"follower_{i}/reward"] = -decay
        series[f"follower_{i}/abs_distance_error"] = 0.005 + 0.02 * decay
        series[f"follower_{i}/abs_angular_error"] = 0.05 + 0.3 * decay
        series[f"follower_{i}/share_3x3"] = 1 - 0.9 * decay
    return series


def test_draw_curves_writes_png(tmp_path):
    path = draw_curves(curve_series(), tmp_path / "curves.png")
    width, height = png_size(path)
    assert (width, height) == (1650, 1050)  # 11 x 7 in at 150 dpi
    assert path.stat().st_size > 50_000


def test_draw_curves_tolerates_missing_keys(tmp_path):
    series = curve_series()
    partial = {k: v for k, v in series.items() if "reward" in k or k == "follower_2/share_3x3"}  # no steps, no errors
    partial["follower_1/reward"] = partial["follower_1/reward"][:100]  # shorter series
    partial["unrelated"] = np.zeros(3)
    path = draw_curves(partial, tmp_path / "partial.png")
    assert png_size(path) == (1650, 1050)
    assert png_size(draw_curves({}, tmp_path / "empty.png")) == (1650, 1050)


def test_heatmap_figure_texts_outlines_and_ticks_come_from_the_data():
    rng = np.random.default_rng(5)
    visits = {"follower_1": rng.integers(0, 30, (9, 9)) * (rng.random((9, 9)) < 0.4), "follower_2": np.eye(9, dtype=int)}
    visits["follower_1"][4, 4] = 500
    distance_edges = log_edges(9, 0.06, 0.01)
    figure = heatmap_figure(visits, distance_edges, log_edges(9, math.pi / 2, math.radians(6)))
    panels = [ax for ax in figure.axes if ax.get_title()]
    assert [ax.get_title().splitlines()[0] for ax in panels] == ["follower_1", "follower_2"]
    for ax, agent in zip(panels, ("follower_1", "follower_2")):
        counts = visits[agent]
        drawn = {(round(t.get_position()[0] - 0.5), round(t.get_position()[1] - 0.5)): t.get_text() for t in ax.texts}
        expected = {(i, j): text for (i, j), text in np.ndenumerate(cell_labels(counts)) if text}
        assert drawn == expected  # one label per visited cell, at (distance, angle), nowhere else
        share = counts / counts.sum()
        assert f"optimal cell {format_percent(share[4, 4])} %" in ax.get_title()
        assert f"3×3 block {format_percent(share[3:6, 3:6].sum())} %" in ax.get_title()
        boxes = sorted((p.get_width(), p.get_xy()) for p in ax.patches)
        assert boxes == [(1, (4, 4)), (3, (3, 3))]  # optimal cell and its 3x3 block
        assert [t.get_text() for t in ax.get_xticklabels()] == [format_edge(100 * e) for e in distance_edges]
    # the mesh colours are the data's shares; never-visited cells are masked (drawn white)
    mesh = panels[1].collections[0]
    array = mesh.get_array()
    assert array.mask.sum() == 81 - 9
    np.testing.assert_allclose(array.compressed(), np.full(9, 1 / 9))


def test_curves_figure_plots_the_given_series():
    series = curve_series(60)
    figure = curves_figure(series, smooth=5)
    share_ax = figure.axes[3]
    lines = [line for line in share_ax.get_lines() if line.get_linestyle() == "-"]
    np.testing.assert_allclose(lines[0].get_xdata(), series["steps"])
    np.testing.assert_allclose(lines[0].get_ydata(), 100 * series["follower_1/share_3x3"])
    reward_lines = figure.axes[0].get_lines()  # raw + smoothed per follower
    np.testing.assert_allclose(reward_lines[1].get_ydata(), moving_average(series["follower_1/reward"], 5))
    distance_raw = figure.axes[1].get_lines()[0].get_ydata()
    np.testing.assert_allclose(distance_raw, 100 * series["follower_1/abs_distance_error"])  # plotted in cm


def test_curves_legend_names_every_follower_even_without_reward():
    series = {"steps": np.arange(10), "follower_3/abs_angular_error": np.ones(10), "follower_1/share_optimal_cell": np.ones(10)}
    figure = curves_figure(series)
    [legend] = figure.legends
    assert [t.get_text() for t in legend.get_texts()] == ["follower_1", "follower_3"]
