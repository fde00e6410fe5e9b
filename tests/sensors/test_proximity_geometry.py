"""Hand-derived geometry checks of the analytic IR cone scan."""

import math

import numpy as np
import pytest

from formation.sensors.proximity import (
    APERTURE_RAD,
    BODY_RADIUS_M,
    IR_BEARINGS_DEG,
    IR_BEARINGS_RAD,
    RANGE_M,
    activation,
    scan,
)

R = BODY_RADIUS_M
HALF = APERTURE_RAD / 2
NO_WALLS = np.zeros((0, 4))


def ray_circle(origin, angle, centre, radius):
    """First hit distance of the ray origin + s (cos angle, sin angle), s >= 0, on a circle."""
    dx, dy = centre[0] - origin[0], centre[1] - origin[1]
    proj = dx * math.cos(angle) + dy * math.sin(angle)
    perp2 = dx * dx + dy * dy - proj * proj
    return proj - math.sqrt(radius * radius - perp2)


def sensor_origin(k, x=0.0, y=0.0, heading=0.0):
    b = heading + IR_BEARINGS_RAD[k]
    return (x + R * math.cos(b), y + R * math.sin(b))


def transform(poses, dx, dy, rot):
    """Rigidly move a layout: rotate by rot about the origin, then shift by (dx, dy)."""
    c, s = math.cos(rot), math.sin(rot)
    out = poses.copy()
    out[:, 0] = c * poses[:, 0] - s * poses[:, 1] + dx
    out[:, 1] = s * poses[:, 0] + c * poses[:, 1] + dy
    out[:, 2] = poses[:, 2] + rot
    return out


def test_pinned_constants():
    assert R == 0.037
    assert IR_BEARINGS_DEG == (-17, -49, -90, -153, 153, 90, 49, 17)
    assert np.allclose(np.degrees(IR_BEARINGS_RAD), IR_BEARINGS_DEG)
    # the default aperture must keep the ps1/ps6 claim below true (derived in that test)
    assert APERTURE_RAD == pytest.approx(math.radians(70))


@pytest.mark.parametrize("move", [(0.0, 0.0, 0.0), (1.3, -0.4, 2.1), (-5.0, 7.0, -3.0)])
def test_robot_dead_ahead_at_8cm_is_seen_by_ps0_and_ps7_only(move):
    # Robot 1 at the origin facing +x, robot 0 dead ahead, centres 8 cm apart.
    poses = transform(np.array([[0.08, 0.0, 1.0], [0.0, 0.0, 0.0]]), *move)
    d = scan(poses, NO_WALLS)[1]
    seen = np.flatnonzero(np.isfinite(d))
    assert seen.tolist() == [0, 7]
    # ps7 sits at +17 deg on the body: o = R (cos 17, sin 17) = (0.03538, 0.01082). From there the
    # centre (0.08, 0) is at atan2(-0.01082, 0.04462) = -13.6 deg, i.e. 30.6 deg right of the
    # sensor axis: inside the default 70 deg cone (half 35 deg), so the nearest point lies on the
    # line of centres: d = |c - o| - R = sqrt(0.04462^2 + 0.01082^2) - 0.037 = 0.04591 - 0.037.
    o7 = sensor_origin(7)
    to_centre = math.atan2(0.0 - o7[1], 0.08 - o7[0])
    assert math.isclose(math.degrees(to_centre) - 17.0, -30.6, abs_tol=0.05)
    assert 30.6 < math.degrees(HALF)
    expected = math.hypot(0.08 - o7[0], 0.0 - o7[1]) - R
    assert math.isclose(expected, 0.00891, abs_tol=1e-5)
    assert d[7] == pytest.approx(expected, abs=1e-12)
    assert d[0] == pytest.approx(expected, abs=1e-12)  # mirror image
    # The same edge-ray case with a 40 deg cone: the centre is then outside it, and the nearest
    # point lies on the inner edge ray at 17 - 20 = -3 deg from forward. By hand:
    # v = (cos -3, sin -3) = (0.99863, -0.05234), c - o = (0.04462, -0.01082);
    # proj = 0.04512, |c - o|^2 = 0.0021077, perp^2 = 0.0021077 - 0.04512^2 = 0.0000717,
    # hit = proj - sqrt(R^2 - perp^2) = 0.04512 - sqrt(0.001369 - 0.0000717) = 0.00910 m.
    narrow = scan(poses, NO_WALLS, aperture_rad=math.radians(40))[1]
    assert np.flatnonzero(np.isfinite(narrow)).tolist() == [0, 7]
    edge = ray_circle(o7, IR_BEARINGS_RAD[7] - math.radians(20), (0.08, 0.0), R)
    assert math.isclose(edge, 0.00910, abs_tol=1e-5)
    assert narrow[7] == pytest.approx(edge, abs=1e-12)
    assert narrow[0] == pytest.approx(edge, abs=1e-12)
    # ps1 at -49 deg: the centre is at 75.6 deg from its axis and the disc spans +-36.4 deg
    # around that (asin(R / 0.0623)), so it starts 39.2 deg off axis: outside a cone of < 78 deg.
    o1 = sensor_origin(1)
    dist = math.hypot(0.08 - o1[0], 0.0 - o1[1])
    off_axis = math.degrees(math.atan2(-o1[1], 0.08 - o1[0])) + 49.0
    assert off_axis - math.degrees(math.asin(R / dist)) == pytest.approx(39.2, abs=0.05)


def test_centre_inside_cone_reads_gap_between_surfaces():
    # Robot 0 straight along ps7's axis: the nearest point is on the line of centres.
    b = IR_BEARINGS_RAD[7]
    gap = 0.05
    centre = ((2 * R + gap) * math.cos(b), (2 * R + gap) * math.sin(b))
    d = scan(np.array([[*centre, 0.0], [0.0, 0.0, 0.0]]), NO_WALLS)[1]
    assert d[7] == pytest.approx(gap, abs=1e-12)


def test_range_limit():
    # Along ps7's axis: a surface-to-surface gap just under the range is seen, just over is not.
    b = IR_BEARINGS_RAD[7]
    for gap, seen in [(RANGE_M - 1e-6, True), (RANGE_M + 1e-6, False)]:
        c = 2 * R + gap
        d = scan(np.array([[c * math.cos(b), c * math.sin(b), 0.0], [0.0, 0.0, 0.0]]), NO_WALLS)
        assert bool(np.isfinite(d[1]).any()) is seen
    far = scan(np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]), NO_WALLS)
    assert np.isinf(far).all()


def test_robot_behind_a_sensor_is_not_seen():
    # Robot 0 dead astern at 8 cm: the front sensors face away from it.
    d = scan(np.array([[-0.08, 0.0, 0.0], [0.0, 0.0, 0.0]]), NO_WALLS)[1]
    assert np.isinf(d[[0, 1, 2, 5, 6, 7]]).all()
    assert np.isfinite(d[[3, 4]]).all()
    b = IR_BEARINGS_RAD[7]
    o7 = sensor_origin(7)
    # A robot entirely behind ps7's sensing plane (the line through the apex normal to its axis),
    # 10 cm to its left: its disc spans -7.7 to -0.3 cm along the axis, so ps7 cannot see it.
    axis = (math.cos(b), math.sin(b))
    left = (-axis[1], axis[0])
    behind = (o7[0] - 0.04 * axis[0] + 0.1 * left[0], o7[1] - 0.04 * axis[1] + 0.1 * left[1])
    assert np.isinf(scan(np.array([[*behind, 0.0], [0.0, 0.0, 0.0]]), NO_WALLS)[1, 7])
    # Control: 8 cm ahead and 5 cm left, the disc spans 9-55 deg off axis and overlaps the cone.
    ahead = (o7[0] + 0.08 * axis[0] + 0.05 * left[0], o7[1] + 0.08 * axis[1] + 0.05 * left[1])
    assert np.isfinite(scan(np.array([[*ahead, 0.0], [0.0, 0.0, 0.0]]), NO_WALLS)[1, 7])


def test_a_robot_never_senses_itself():
    rng = np.random.default_rng(3)
    poses = np.column_stack([rng.uniform(-0.2, 0.2, 1), rng.uniform(-0.2, 0.2, 1), [0.7]])
    assert np.isinf(scan(poses, NO_WALLS)).all()


def test_apex_inside_another_robot_reads_zero():
    d = scan(np.array([[0.06, 0.0, 0.0], [0.0, 0.0, 0.0]]), NO_WALLS)[1]
    assert d[0] == 0.0 and d[7] == 0.0


def test_thin_wall_distances():
    # Robot at the origin facing +x, wall x = 0.1 from y = -1 to 1.
    wall = np.array([[0.1, -1.0, 0.1, 1.0]])
    d = scan(np.array([[0.0, 0.0, 0.0]]), wall)[0]
    # ps0/ps7 (+-17 deg): the perpendicular from the apex (0 deg) is 17 < 35 deg off axis.
    assert d[0] == pytest.approx(0.1 - R * math.cos(math.radians(17)), abs=1e-12)
    assert d[7] == pytest.approx(d[0], abs=1e-12)
    # ps1/ps6 (+-49 deg): the perpendicular is 49 deg off axis, outside the 35 deg half-angle;
    # the nearest point is on the inner edge ray, at 49 - 35 = 14 deg from forward.
    assert math.radians(49) > HALF
    expected = (0.1 - R * math.cos(math.radians(49))) / math.cos(math.radians(49) - HALF)
    assert d[1] == pytest.approx(expected, abs=1e-12)
    assert d[6] == pytest.approx(expected, abs=1e-12)
    # ps2/ps5 (+-90 deg): nearest edge at 55 deg hits at 0.1 / cos 55 = 0.174 m > range.
    assert 0.1 / math.cos(math.pi / 2 - HALF) > RANGE_M
    assert np.isinf(d[[2, 3, 4, 5]]).all()


def test_capsule_wall_distances():
    rho = 0.01
    wall = np.array([[0.1, -1.0, 0.1, 1.0]])
    d = scan(np.array([[0.0, 0.0, 0.0]]), wall, wall_radius=rho)[0]
    assert d[0] == pytest.approx(0.1 - rho - R * math.cos(math.radians(17)), abs=1e-12)
    expected = (0.1 - rho - R * math.cos(math.radians(49))) / math.cos(math.radians(49) - HALF)
    assert d[1] == pytest.approx(expected, abs=1e-12)
    # The round end cap: a short wall ending right in front of ps7, seen end-on.
    b = IR_BEARINGS_RAD[7]
    o7 = sensor_origin(7)
    tip = (o7[0] + 0.05 * math.cos(b), o7[1] + 0.05 * math.sin(b))
    stub = np.array([[*tip, tip[0] + 0.2 * math.cos(b), tip[1] + 0.2 * math.sin(b)]])
    d = scan(np.array([[0.0, 0.0, 0.0]]), stub, wall_radius=rho)[0]
    assert d[7] == pytest.approx(0.05 - rho, abs=1e-12)
    d_thin = scan(np.array([[0.0, 0.0, 0.0]]), stub)[0]
    assert d_thin[7] == pytest.approx(0.05, abs=1e-12)


def test_wall_behind_sensor_not_seen():
    wall = np.array([[-0.1, -1.0, -0.1, 1.0]])
    d = scan(np.array([[0.0, 0.0, 0.0]]), wall)[0]
    assert np.isinf(d[[0, 1, 2, 5, 6, 7]]).all()
    # ps3/ps4 at +-153 deg: the perpendicular (180 deg) is 27 deg off axis, inside the cone.
    assert math.radians(27) < HALF
    assert d[3] == pytest.approx(0.1 + R * math.cos(math.radians(153)), abs=1e-12)
    assert d[4] == pytest.approx(d[3], abs=1e-12)


def test_wall_parallel_to_an_edge_ray():
    # ps7's left edge ray points at 17 + 35 = 52 deg. A wall along that exact direction, 2 cm to
    # its right (the cone side), starting abreast of the apex: the slope against the left edge is
    # exactly 0 (a division by zero inside scan). The wall enters the cone where the right edge
    # ray, at the aperture angle (70 deg) from the wall, meets it: at 0.02 / sin(70 deg).
    b = IR_BEARINGS_RAD[7] + HALF
    o7 = sensor_origin(7)
    start = (o7[0] + 0.02 * math.sin(b), o7[1] - 0.02 * math.cos(b))
    wall = np.array([[*start, start[0] + math.cos(b), start[1] + math.sin(b)]])
    d = scan(np.array([[0.0, 0.0, 0.0]]), wall)[0]
    assert not np.isnan(d).any()
    assert d[7] == pytest.approx(0.02 / math.sin(APERTURE_RAD), abs=1e-12)


def test_rigid_motion_invariance():
    rng = np.random.default_rng(11)
    poses = np.array([[0.0, 0.0, 0.3], [0.1, 0.02, -1.0], [0.05, -0.1, 2.0], [-0.09, 0.03, 0.0]])
    walls = np.array([[-0.2, -0.2, 0.25, -0.15], [0.2, -0.2, 0.15, 0.2]])
    base = scan(poses, walls)
    for _ in range(5):
        dx, dy, rot = rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)
        moved_walls = np.column_stack([
            transform(np.column_stack([walls[:, :2], np.zeros(2)]), dx, dy, rot)[:, :2],
            transform(np.column_stack([walls[:, 2:], np.zeros(2)]), dx, dy, rot)[:, :2],
        ])
        moved = scan(transform(poses, dx, dy, rot), moved_walls)
        np.testing.assert_allclose(moved, base, atol=1e-12)


def test_custom_bearings_aperture_and_range():
    # one forward sensor with a 10 deg cone and 0.5 m range: sees a robot 0.3 m ahead, on axis.
    poses = np.array([[0.3, 0.0, 0.0], [0.0, 0.0, 0.0]])
    d = scan(poses, NO_WALLS, bearings=(0.0,), aperture_rad=math.radians(10), range_m=0.5)
    assert d.shape == (2, 1)
    assert d[1, 0] == pytest.approx(0.3 - 2 * R, abs=1e-12)
    # bigger bodies shrink the gap
    d = scan(poses, NO_WALLS, bearings=(0.0,), range_m=0.5, body_radius=0.05)
    assert d[1, 0] == pytest.approx(0.3 - 0.1, abs=1e-12)


def test_activation():
    d = np.array([0.0, 0.075, RANGE_M, np.inf])
    np.testing.assert_allclose(activation(d), [1.0, 0.5, 0.0, 0.0])
    np.testing.assert_allclose(activation(np.array([0.05]), range_m=0.1), [0.5])


def test_bad_shapes_and_degenerate_walls_are_rejected():
    with pytest.raises(ValueError):
        scan(np.zeros((2, 2)), NO_WALLS)
    with pytest.raises(ValueError):
        scan(np.zeros((1, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError):
        scan(np.zeros((1, 3)), np.array([[0.1, 0.1, 0.1, 0.1]]))
    assert scan(np.zeros((1, 3)), np.zeros((0,))).shape == (1, 8)  # "no walls" in any empty shape
    assert scan(np.zeros((0, 3)), NO_WALLS).shape == (0, 8)


def test_degenerate_alignments_never_leak_nan():
    # Touching robots, headings on the sensor/edge angles, walls through apexes and along axes.
    angles = [0.0, math.pi / 2, math.pi, IR_BEARINGS_RAD[0], HALF, -HALF, IR_BEARINGS_RAD[7] + HALF]
    walls = np.array([[-0.3, 0.0, 0.3, 0.0], [0.0, -0.3, 0.0, 0.3], [2 * R, -0.2, 2 * R, 0.2]])
    for heading in angles:
        poses = np.array([[0.0, 0.0, heading], [2 * R, 0.0, -heading], [0.0, 2 * R, heading]])
        for wall_radius in (0.0, 0.005):
            d = scan(poses, walls, wall_radius=wall_radius)
            assert not np.isnan(d).any()
            assert (d >= 0.0).all()
            # heading 0: robot 1 touches robot 0 dead ahead. From ps0's apex R (cos 17, -sin 17) its
            # centre is at R (2 - cos 17, sin 17), 15.6 deg left of forward = 32.6 deg off the axis
            # (inside the 35 deg half-angle): the gap is R (|(2 - cos 17, sin 17)| - 1) = 3.1 mm.
            if heading == 0.0:
                b = math.radians(17)
                gap = R * (math.hypot(2 - math.cos(b), math.sin(b)) - 1)
                assert d[0, 0] == pytest.approx(gap, abs=1e-12)
