"""Pinned estimator on hand cases; the precomputed class equals the reference function bit for bit."""

from __future__ import annotations

import math
import random

import pytest

from embedded.estimator import DEFAULT_BEARINGS_RAD, Estimator, estimate_errors

R = 0.037
RANGE = 0.15
OPT = 0.13
INF = math.inf


def _est(distances: list[float], use: tuple[int, ...] = (0, 1, 2, 5, 6, 7)) -> tuple[float, float, bool]:
    return estimate_errors(distances, body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=RANGE, optimal_distance=OPT, use=use)


def test_default_bearings_are_spec_degrees() -> None:
    assert [round(math.degrees(b)) for b in DEFAULT_BEARINGS_RAD] == [-17, -49, -90, -153, 153, 90, 49, 17]


def test_single_front_right_sensor() -> None:
    de, ae, lost = _est([0.05, INF, INF, INF, INF, INF, INF, INF])
    assert not lost
    assert de == pytest.approx(0.05 + 2 * R - OPT, abs=1e-15)
    assert ae == pytest.approx(math.radians(-17), abs=1e-15)


def test_symmetric_pair_gives_zero_bearing_and_nearest_distance() -> None:
    de, ae, lost = _est([0.04, INF, INF, INF, INF, INF, INF, 0.04])
    assert (de, lost) == (pytest.approx(0.04 + 0.074 - 0.13, abs=1e-15), False)
    assert abs(ae) < 1e-15


def test_weighted_circular_mean() -> None:
    # ps1 (-49 deg) at half range: a = 0.5; ps6 (+49 deg) touching: a = 1
    de, ae, lost = _est([INF, 0.075, INF, INF, INF, INF, 0.0, INF])
    b = math.radians(49)
    assert ae == pytest.approx(math.atan2(0.5 * math.sin(-b) + math.sin(b), 0.5 * math.cos(b) + math.cos(b)), abs=1e-15)
    assert ae == pytest.approx(math.atan(math.tan(b) / 3), abs=1e-12)
    assert de == pytest.approx(0.0 + 2 * R - OPT, abs=1e-15)


def test_lost_cases() -> None:
    assert _est([INF] * 8) == (0.0, 0.0, True)
    # only the rear sensors see something: they are not used by default
    assert _est([INF, INF, INF, 0.01, 0.01, INF, INF, INF]) == (0.0, 0.0, True)
    # ... but count when `use` includes them: ps3 at -153 deg alone
    de, ae, lost = _est([INF, INF, INF, 0.01, INF, INF, INF, INF], use=tuple(range(8)))
    assert not lost and ae == pytest.approx(math.radians(-153), abs=1e-15)


def test_object_exactly_at_range_is_seen_with_zero_activation() -> None:
    de, ae, lost = _est([RANGE] + [INF] * 7)
    assert (lost, ae) == (False, 0.0)
    assert de == pytest.approx(RANGE + 2 * R - OPT, abs=1e-15)


def test_class_equals_reference_bit_for_bit() -> None:
    rng = random.Random(11)
    est = Estimator(body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=RANGE, optimal_distance=OPT)
    for _ in range(3000):
        d = [rng.uniform(0.0, RANGE) if rng.random() < 0.4 else INF for _ in range(8)]
        assert est(d) == _est(d)
    est_dict = Estimator.from_dict(
        {"body_radius_m": R, "bearings_rad": list(DEFAULT_BEARINGS_RAD), "range_m": RANGE, "optimal_distance_m": OPT, "use": [0, 7]}
    )
    d = [0.02, 0.01, INF, INF, INF, INF, INF, 0.03]
    assert est_dict(d) == _est(d, use=(0, 7))
    with pytest.raises(ValueError):
        Estimator(body_radius=R, bearings=[0.0] * 7, range_m=RANGE, optimal_distance=OPT)


def test_finite_reading_beyond_range_counts_for_distance_but_not_bearing() -> None:
    # ps7 beyond the range (a clamped to 0) cannot pull the bearing; the nearest reading still wins
    de, ae, lost = _est([0.05, INF, INF, INF, INF, INF, INF, 0.2])
    assert not lost and ae == pytest.approx(math.radians(-17), abs=1e-15)
    de, ae, lost = _est([INF] * 7 + [0.2])
    assert (lost, ae) == (False, 0.0) and de == pytest.approx(0.2 + 2 * R - OPT, abs=1e-15)
