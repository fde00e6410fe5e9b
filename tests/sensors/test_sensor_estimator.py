"""Error measures: ground truth from poses, and estimator v2 from IR readings."""

import math

import numpy as np
import pytest

from formation.sensors.estimator import (
    FRONT_SENSORS,
    absolute_errors,
    estimate_from_readings,
    wrap_angle,
)
from formation.sensors.proximity import APERTURE_RAD, BODY_RADIUS_M, IR_BEARINGS_RAD, RANGE_M, scan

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
    # ps0 and ps7 both read 0.03 m: the centre (x, 0) lies inside both 70-deg cones, where
    # |c - o_k| = d + r, i.e. (x - r cos 17)^2 + (r sin 17)^2 = (0.03 + r)^2.
    d = np.full((1, 8), np.inf)
    d[0, 0] = d[0, 7] = 0.03
    de, ae, lost = estimate_from_readings(d, optimal_distance=0.1)
    b = math.radians(17)
    x = R * math.cos(b) + math.sqrt((0.03 + R) ** 2 - (R * math.sin(b)) ** 2)
    assert not lost[0]
    assert de[0] == pytest.approx(x - 0.1, abs=1e-12)
    assert ae[0] == pytest.approx(0.0, abs=1e-12)
    # nearer on the right sensor: the robot is to the right
    d[0, 0] = 0.02
    _, ae, _ = estimate_from_readings(d, optimal_distance=0.1)
    assert ae[0] < 0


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


def grid_errors(aperture_rad: float):
    """Estimator minus ground truth for a leader placed on a grid in front of a follower."""
    distances = np.linspace(0.08, 0.20, 25)
    bearings = np.radians(np.linspace(-60.0, 60.0, 49))
    dd, bb = np.meshgrid(distances, bearings, indexing="ij")
    rows = []
    for d, b in zip(dd.ravel(), bb.ravel()):
        poses = np.array([[d * math.cos(b), d * math.sin(b), 0.7], [0.0, 0.0, 0.0]])
        truth_d, truth_a = absolute_errors(poses, 0.12)
        readings = scan(poses, np.zeros((0, 4)), aperture_rad=aperture_rad)[1:]
        est_d, est_a, lost = estimate_from_readings(readings, optimal_distance=0.12, aperture_rad=aperture_rad)
        rows.append((est_d[0] - truth_d[0], est_a[0] - truth_a[0], lost[0]))
    return np.array(rows)


def test_estimator_vs_ground_truth_on_grid():
    # 70-deg cones overlap: on this grid two adjacent cones always contain or clip the target,
    # so the geometric inversion is exact (v1, the activation-weighted mean: 4.4 deg mean error).
    err = grid_errors(APERTURE_RAD)
    assert not err[:, 2].any()  # 0.08-0.20 m and +-60 deg is inside the sensing area
    assert np.abs(err[:, 0]).max() < 1e-9
    assert np.abs(err[:, 1]).max() < 1e-9


def test_estimator_vs_ground_truth_on_grid_narrow_cones():
    # 40-deg cones (the scenarios' default): some placements are seen by one sensor only and fall
    # back to its axis (error up to half the gap between sensor axes); the rest stay exact.
    # benchmarks/sensors.py --accuracy --aperture-deg 40: mean 1.14 deg, max 11.0 deg, 0.91 mm.
    err = grid_errors(math.radians(40))
    assert not err[:, 2].any()
    ang = np.degrees(np.abs(err[:, 1]))
    assert np.abs(err[:, 0]).max() < 0.001
    assert ang.mean() < 1.2 and ang.max() < 11.5
    assert np.mean(ang < 1e-6) > 0.6  # most placements exact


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


def test_axis_fallback_by_hand_and_aperture_check():
    # ps1 (-49 deg) alone: the centre is put on its axis at d + r from its apex
    d = np.full((1, 8), np.inf)
    d[0, 1] = 0.05
    de, ae, _ = estimate_from_readings(d, optimal_distance=0.0)
    assert de[0] == pytest.approx(0.05 + 2 * R) and ae[0] == pytest.approx(math.radians(-49))
    with pytest.raises(ValueError):
        estimate_from_readings(d, optimal_distance=0.0, aperture_rad=0.0)
