"""Learning-curve figure: the data it plots, and that it writes a PNG."""

import numpy as np

from buzzwire.report import curve, draw_curves


def test_curve_skips_intervals_without_episodes():
    rows = [{"step": 10, "episodes": 0}, {"step": 20, "episodes": 3, "mean_length": 150.0}, {"step": 30, "episodes": 1, "mean_length": 400.0}]
    steps, values = curve(rows, "mean_length")
    assert np.array_equal(steps, [20.0, 30.0]) and np.array_equal(values, [150.0, 400.0])


def test_draw_curves_writes_a_png(tmp_path):
    row = {"episodes": 2, "mean_length": 200.0, "mean_return": 10.0, "min_return": -100.0, "max_return": 2000.0}
    metrics = {"training": [{"step": 5, **row}], "validation": [{"step": 5, **row}, {"step": 9, **row}], "kept_step": 9}
    draw_curves(metrics, tmp_path / "c.png")
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"
