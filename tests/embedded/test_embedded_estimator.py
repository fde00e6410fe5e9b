"""Estimator v2 (stdlib): hand cases, exact recovery against an independent cone model, errors."""

from __future__ import annotations

import math
import random

import pytest

from embedded.estimator import (
    DEFAULT_APERTURE_RAD,
    DEFAULT_BEARINGS_RAD,
    Estimator,
    adjacent_pairs,
    circle_intersections,
    estimate_errors,
)

R = 0.037
RANGE = 0.15
OPT = 0.13
INF = math.inf
FRONT = (0, 1, 2, 5, 6, 7)


def _est(distances: list[float], use: tuple[int, ...] = FRONT, aperture: float = DEFAULT_APERTURE_RAD) -> tuple[float, float, bool]:
    return estimate_errors(distances, body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=RANGE,
                           optimal_distance=OPT, use=use, aperture_rad=aperture)


def cone_reading(cx: float, cy: float, bearing: float, aperture: float) -> float:
    """Independent model: distance from the sensor apex to the target disc inside the cone.

    Sampled densely over the cone's directions (ray-circle intersection per direction, 4001 rays):
    the minimum over rays converges to the exact sector distance.
    """
    ox, oy = R * math.cos(bearing), R * math.sin(bearing)
    best = INF
    n = 4000
    for i in range(n + 1):
        a = bearing - aperture / 2 + aperture * i / n
        vx, vy = math.cos(a), math.sin(a)
        fx, fy = cx - ox, cy - oy
        along = fx * vx + fy * vy
        miss2 = fx * fx + fy * fy - along * along
        if along > 0 and miss2 <= R * R:
            best = min(best, along - math.sqrt(R * R - miss2))
    return best if best <= RANGE else INF


def test_default_bearings_are_spec_degrees() -> None:
    assert [round(math.degrees(b)) for b in DEFAULT_BEARINGS_RAD] == [-17, -49, -90, -153, 153, 90, 49, 17]
    assert adjacent_pairs(DEFAULT_BEARINGS_RAD, FRONT) == [(2, 1), (1, 0), (0, 7), (7, 6), (6, 5)]


def test_circle_intersections_by_hand() -> None:
    # 3-4-5 triangle: circles of radius 5 around (0, 0) and (8, 0) meet at (4, +-3); left of A->B first
    assert circle_intersections(0.0, 0.0, 5.0, 8.0, 0.0, 5.0) == [(4.0, 3.0), (4.0, -3.0)]
    assert circle_intersections(0.0, 0.0, 1.0, 8.0, 0.0, 1.0) == []  # too far apart
    assert circle_intersections(1.0, 1.0, 1.0, 1.0, 1.0, 1.0) == []  # concentric


def test_single_sensor_uses_its_axis() -> None:
    de, ae, lost = _est([0.05, INF, INF, INF, INF, INF, INF, INF])
    assert not lost
    assert de == pytest.approx(0.05 + 2 * R - OPT, abs=1e-15)
    assert ae == pytest.approx(math.radians(-17), abs=1e-15)


def test_symmetric_pair_trilaterates_dead_ahead() -> None:
    # centre (x, 0) inside both cones: (x - r cos b)^2 + (r sin b)^2 = (d + r)^2
    d, b = 0.03, math.radians(17)
    x = R * math.cos(b) + math.sqrt((d + R) ** 2 - (R * math.sin(b)) ** 2)
    de, ae, lost = _est([d, INF, INF, INF, INF, INF, INF, d])
    assert not lost and de == pytest.approx(x - OPT, abs=1e-12) and abs(ae) < 1e-12


def test_lost_cases() -> None:
    assert _est([INF] * 8) == (0.0, 0.0, True)
    # only the rear sensors see something: they are not used by default
    assert _est([INF, INF, INF, 0.01, 0.01, INF, INF, INF]) == (0.0, 0.0, True)
    # ... but count when `use` includes them: ps3 at -153 deg alone
    de, ae, lost = _est([INF, INF, INF, 0.01, INF, INF, INF, INF], use=tuple(range(8)))
    assert not lost and ae == pytest.approx(math.radians(-153), abs=1e-15)


@pytest.mark.parametrize("aperture_deg", [70.0, 40.0])
def test_exact_wherever_two_adjacent_cones_see_the_target(aperture_deg: float) -> None:
    aperture = math.radians(aperture_deg)
    est = Estimator(body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=RANGE, optimal_distance=0.0,
                    aperture_rad=aperture)
    rng = random.Random(3)
    checked = 0
    while checked < 25:
        dist, bearing = rng.uniform(0.08, 0.18), rng.uniform(-1.3, 1.3)
        cx, cy = dist * math.cos(bearing), dist * math.sin(bearing)
        readings = [cone_reading(cx, cy, DEFAULT_BEARINGS_RAD[s], aperture) if s in FRONT else INF for s in range(8)]
        if not any(readings[j] < INF and readings[k] < INF for j, k in adjacent_pairs(DEFAULT_BEARINGS_RAD, FRONT)):
            continue
        de, ae, lost = est(readings)
        # the sampled model is within ~1e-7 m of the exact sector distance
        assert not lost and de == pytest.approx(dist, abs=2e-5) and ae == pytest.approx(bearing, abs=5e-4)
        checked += 1


def test_class_and_dict_and_function_agree() -> None:
    rng = random.Random(11)
    est = Estimator(body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=RANGE, optimal_distance=OPT)
    for _ in range(500):
        d = [rng.uniform(0.0, RANGE) if rng.random() < 0.4 else INF for _ in range(8)]
        assert est(d) == _est(d)
    est_dict = Estimator.from_dict(
        {"body_radius_m": R, "bearings_rad": list(DEFAULT_BEARINGS_RAD), "range_m": RANGE,
         "aperture_rad": 0.7, "optimal_distance_m": OPT, "use": [0, 7]}
    )
    d = [0.02, 0.01, INF, INF, INF, INF, INF, 0.03]
    assert est_dict(d) == _est(d, use=(0, 7), aperture=0.7)
    assert est_dict.centre([INF] * 8) is None


def test_bad_geometry_is_refused() -> None:
    with pytest.raises(ValueError):
        Estimator(body_radius=R, bearings=[0.0] * 7, range_m=RANGE, optimal_distance=OPT)
    with pytest.raises(ValueError):
        Estimator(body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=0.0, optimal_distance=OPT)
    with pytest.raises(ValueError):
        Estimator(body_radius=R, bearings=DEFAULT_BEARINGS_RAD, range_m=RANGE, optimal_distance=OPT, aperture_rad=math.pi)
