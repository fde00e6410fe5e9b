"""Calibration: the default table is SPEC section 3's curve stretched to 0.15 m; monotone; round trips."""

from __future__ import annotations

import math
import random

import pytest

from embedded.calibration import Calibration, default_calibration


def test_default_table_is_the_stretched_webots_curve() -> None:
    cal = default_calibration()
    assert cal.intensities == [4095, 2133, 1466, 601, 384, 235, 158, 120, 104, 67]
    assert cal.distances_m[0] == 0.0
    assert cal.distances_m[-1] == pytest.approx(0.15, rel=1e-12)
    assert cal.distances_m[3] == pytest.approx(0.015 * 0.15 / 0.07, rel=1e-12)


def test_hand_interpolation() -> None:
    cal = default_calibration()
    d1, d2 = 0.01 * 0.15 / 0.07, 0.015 * 0.15 / 0.07
    # halfway between the 1466 and 601 points
    assert cal.intensity_to_distance((1466 + 601) / 2) == pytest.approx((d1 + d2) / 2, rel=1e-12)
    assert cal.distance_to_intensity((d1 + d2) / 2) == pytest.approx((1466 + 601) / 2, rel=1e-12)
    assert cal.intensity_to_distance(4095) == 0.0 and cal.intensity_to_distance(5000) == 0.0
    assert cal.intensity_to_distance(67) == cal.range_m
    assert cal.intensity_to_distance(66.9) == math.inf and cal.intensity_to_distance(0) == math.inf
    assert cal.distance_to_intensity(math.inf) == 0.0 and cal.distance_to_intensity(0.2) == 0.0
    assert cal.distance_to_intensity(-1.0) == 4095


def test_monotone_both_ways() -> None:
    cal = default_calibration()
    levels = [x * 0.5 for x in range(0, 2 * 4096)]
    dist = [cal.intensity_to_distance(v) for v in levels]
    assert all(b <= a for a, b in zip(dist, dist[1:]))
    ds = [i * 0.15 / 5000 for i in range(5001)]
    vals = [cal.distance_to_intensity(d) for d in ds]
    assert all(b < a for a, b in zip(vals, vals[1:]))


def test_round_trip() -> None:
    cal = default_calibration()
    rng = random.Random(3)
    for _ in range(2000):
        d = rng.uniform(0.0, cal.range_m)
        assert cal.intensity_to_distance(cal.distance_to_intensity(d)) == pytest.approx(d, abs=1e-12)
        v = rng.uniform(67.0, 4095.0)
        assert cal.distance_to_intensity(cal.intensity_to_distance(v)) == pytest.approx(v, abs=1e-9)
    # integer readings as the firmware sends them: "nothing" survives, distances within a unit's slope
    assert cal.distances(cal.readings([math.inf] * 8)) == [math.inf] * 8
    for d in (0.0, 0.01, 0.05, 0.1, 0.149):
        (back,) = cal.distances(cal.readings([d]))
        assert abs(back - d) < 1e-3


def test_dict_round_trip_and_rejects_bad_tables() -> None:
    cal = default_calibration()
    again = Calibration.from_dict(cal.to_dict())
    assert again.distances_m == cal.distances_m and again.intensities == cal.intensities
    for d, v in [([0.0, 0.1], [10.0, 20.0]), ([0.1, 0.0], [20.0, 10.0]), ([0.0], [1.0]), ([0.0, 0.1], [5000.0, 1.0])]:
        with pytest.raises(ValueError):
            Calibration(d, v)
