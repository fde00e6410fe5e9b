"""Error measures: ground truth from poses, and the pinned estimator from IR readings."""

import math

import numpy as np
import pytest

from formation.sensors.estimator import (
    FRONT_SENSORS,
    absolute_errors,
    estimate_from_readings,
    wrap_angle,
)
from formation.sensors.proximity import BODY_RADIUS_M, IR_BEARINGS_RAD, RANGE_M, scan

R = BODY_RADIUS_M


def test_wrap_angle_half_open_interval():
    x = np.array([0.0, math.pi, -math.pi, 3 * math.pi, 2 * math.pi + 0.1, -0.1 - 2 * math.pi])
    expected = [0.0, math.pi, math.pi, math.pi, 0.1, -0.1]
    np.testing.assert_allclose(wrap_angle(x), expected, atol=1e-12)


def test_absolute_errors_by_hand():
    # leader at (0.1, 0.1); follower 1 at the origin facing +x: distance sqrt(0.02), bearing +45 deg
    # follower 2 at (0.1, 0.3) facing -y (heading -90 deg), robot in front (0, 0) is at
    # atan2(-0.3, -0.1) = -108.43 deg in the world, i.e. -18.43 deg relative = to its right.
    poses = np.array([[0.1, 0.1, 2.0], [0.0, 0.0, 0.0], [0.1, 0.3, -math.pi / 2]])
    dist_err, ang_err = absolute_errors(poses, optimal_distance=0.1)
    np.testing.assert_allclose(dist_err, [math.sqrt(0.02) - 0.1, math.sqrt(0.1) - 0.1])
    np.testing.assert_allclose(ang_err, [math.pi / 4, -math.atan2(0.1, 0.3)])


def test_absolute_bearing_wraps_across_pi():
    # follower facing +170 deg, leader straight "behind-left" at world angle -170 deg: +20 deg.
    poses = np.array([[math.cos(math.radians(-170)), math.sin(math.radians(-170)), 0.0],
                      [0.0, 0.0, math.radians(170)]])
    _, ang = absolute_errors(poses, 0.5)
    assert ang[0] == pytest.approx(math.radians(20))


def test_estimate_by_hand_from_two_readings():
    # ps0 reads 0.03 m, ps7 reads 0.06 m: a0 = 0.8, a7 = 0.6 (range 0.15).
    d = np.full((1, 8), np.inf)
    d[0, 0], d[0, 7] = 0.03, 0.06
    de, ae, lost = estimate_from_readings(d, optimal_distance=0.1)
    b = math.radians(17)
    bearing = math.atan2(0.8 * math.sin(-b) + 0.6 * math.sin(b), (0.8 + 0.6) * math.cos(b))
    assert not lost[0]
    assert de[0] == pytest.approx(0.03 + 2 * R - 0.1)
    assert ae[0] == pytest.approx(bearing)
    assert ae[0] < 0  # nearer on the right sensor: to the right


def test_lost_and_rear_sensors_are_ignored():
    d = np.full((3, 8), np.inf)
    d[1, 3] = 0.01  # only a rear sensor: the follower behind, not the robot in front
    d[2, 4] = 0.02
    d[2, 5] = 0.1
    de, ae, lost = estimate_from_readings(d, optimal_distance=0.1)
    assert lost.tolist() == [True, True, False]
    assert de[:2].tolist() == [0.0, 0.0] and ae[:2].tolist() == [0.0, 0.0]
    assert de[2] == pytest.approx(0.1 + 2 * R - 0.1)  # ps4 ignored although nearer
    assert ae[2] == pytest.approx(math.pi / 2)  # ps5 alone
    assert FRONT_SENSORS == (0, 1, 2, 5, 6, 7)
    de_all, _, lost_all = estimate_from_readings(d, optimal_distance=0.1, use=range(8))
    assert not lost_all[1] and de_all[1] == pytest.approx(0.01 + 2 * R - 0.1)


def test_custom_geometry_arguments():
    d = np.array([[0.05, np.inf]])
    de, ae, lost = estimate_from_readings(d, optimal_distance=0.2, bearings=(0.3, -0.3),
                                          body_radius=0.05, range_m=0.1, use=(0, 1))
    assert de[0] == pytest.approx(0.05 + 0.1 - 0.2) and ae[0] == pytest.approx(0.3)


def grid_errors():
    """Estimator minus ground truth for a leader placed on a grid in front of a follower."""
    distances = np.linspace(0.08, 0.20, 25)
    bearings = np.radians(np.linspace(-60.0, 60.0, 49))
    dd, bb = np.meshgrid(distances, bearings, indexing="ij")
    rows = []
    for d, b in zip(dd.ravel(), bb.ravel()):
        poses = np.array([[d * math.cos(b), d * math.sin(b), 0.7], [0.0, 0.0, 0.0]])
        truth_d, truth_a = absolute_errors(poses, 0.12)
        readings = scan(poses, np.zeros((0, 4)))[1:]
        est_d, est_a, lost = estimate_from_readings(readings, optimal_distance=0.12)
        rows.append((est_d[0] - truth_d[0], est_a[0] - truth_a[0], lost[0]))
    return np.array(rows)


def test_estimator_vs_ground_truth_on_grid():
    err = grid_errors()
    assert not err[:, 2].any()  # 0.08-0.20 m and +-60 deg is inside the sensing area
    dist, ang = np.abs(err[:, 0]), np.abs(err[:, 1])
    # The nearest reading is never shorter than the true surface gap along the line of centres,
    # so the distance estimate can only overestimate.
    assert err[:, 0].min() > -1e-12
    # Bounds a bit above what benchmarks/sensors.py --accuracy measures (docs/sensors.md):
    # distance max 2.9 mm, bearing mean 4.4 deg, max 14.7 deg.
    assert dist.max() < 0.0031
    assert math.degrees(ang.mean()) < 4.6
    assert math.degrees(ang.max()) < 15.0


def test_estimator_exact_dead_ahead_and_on_a_sensor_axis():
    # dead ahead: symmetric ps0/ps7 readings -> bearing exactly 0
    poses = np.array([[0.1, 0.0, 0.0], [0.0, 0.0, 0.0]])
    _, ae, _ = estimate_from_readings(scan(poses, np.zeros((0, 4)))[1:], optimal_distance=0.1)
    assert ae[0] == pytest.approx(0.0, abs=1e-12)
    # on ps5's axis (+90 deg) at 0.09 m, 40 deg cones: only ps5 sees it -> bearing 90 deg and
    # the distance is exact (the nearest point is on the line of centres)
    poses = np.array([[0.0, 0.09, 0.0], [0.0, 0.0, 0.0]])
    d = scan(poses, np.zeros((0, 4)), aperture_rad=math.radians(40))[1:]
    assert np.isfinite(d[0]).sum() == 1
    de, ae, _ = estimate_from_readings(d, optimal_distance=0.1)
    assert de[0] == pytest.approx(0.09 - 0.1, abs=1e-12)
    assert ae[0] == pytest.approx(math.pi / 2)


def test_beyond_range_is_lost():
    gap = RANGE_M + 0.01
    poses = np.array([[2 * R + gap, 0.0, 0.0], [0.0, 0.0, 0.0]])
    _, _, lost = estimate_from_readings(scan(poses, np.zeros((0, 4)))[1:], optimal_distance=0.1)
    assert lost[0]
    assert len(IR_BEARINGS_RAD) == 8


def sequential_reference(row, use=FRONT_SENSORS, optimal=0.1):
    """Plain-Python form of the pinned algorithm, summed in sensor order (as embedded/ does)."""
    nearest, s, c = math.inf, 0.0, 0.0
    for k in use:
        nearest = min(nearest, row[k])
        a = 1.0 - row[k] / RANGE_M
        if a > 0.0:
            s += a * math.sin(IR_BEARINGS_RAD[k])
            c += a * math.cos(IR_BEARINGS_RAD[k])
    if nearest == math.inf:
        return 0.0, 0.0, True
    return nearest + 2.0 * R - optimal, math.atan2(s, c), False


def test_bit_identical_to_sequential_python():
    rng = np.random.default_rng(5)
    d = np.where(rng.random((3000, 8)) < 0.4, rng.uniform(0.0, 0.16, (3000, 8)), np.inf)
    de, ae, lost = estimate_from_readings(d, optimal_distance=0.1)
    for i in range(d.shape[0]):
        assert (de[i], ae[i], bool(lost[i])) == sequential_reference(d[i].tolist())
