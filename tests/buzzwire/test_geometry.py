"""Loop corners, the hit test, progress and goal indices (eqs. 4.3-4.5) on hand-made cases."""

import math

import numpy as np
import pytest

from buzzwire.geometry import (
    corner_distance_sq,
    goal_index,
    hits,
    loop_corners,
    loop_corners_local,
    progress_index,
    to_loop_frame,
)

D, T, R = 10.0, 1.0, 1.0


def test_corners_at_zero_heading_follow_figure_4_4():
    # A back-left, B front-left, C back-right, D front-right; left = +y at heading 0
    a, b, c, d = loop_corners((3.0, 4.0, 0.0), D, T)
    assert a == pytest.approx((2.5, 9.0)) and b == pytest.approx((3.5, 9.0))
    assert c == pytest.approx((2.5, -1.0)) and d == pytest.approx((3.5, -1.0))


def test_corners_rotate_with_the_loop():
    # heading 90 deg: forward is +y, left is -x
    a, b, c, d = loop_corners((0.0, 0.0, math.pi / 2), D, T)
    assert b == pytest.approx((-5.0, 0.5)) and d == pytest.approx((5.0, 0.5))
    assert a == pytest.approx((-5.0, -0.5)) and c == pytest.approx((5.0, -0.5))


def test_to_loop_frame_inverts_the_pose():
    pose = (1.0, -2.0, 0.7)
    corners = loop_corners(pose, D, T)
    u, w = to_loop_frame(corners[:, 0], corners[:, 1], pose)
    assert np.column_stack((u, w)) == pytest.approx(loop_corners_local(D, T))


def test_corner_distance_is_the_minimum_over_the_four_corners():
    rng = np.random.default_rng(3)
    u, w = rng.uniform(-8, 8, 200), rng.uniform(-8, 8, 200)
    corners = loop_corners_local(D, T)
    brute = ((u[:, None] - corners[None, :, 0]) ** 2 + (w[:, None] - corners[None, :, 1]) ** 2).min(axis=1)
    assert corner_distance_sq(u, w, D, T) == pytest.approx(brute)


def test_hit_at_exactly_r_wire_and_not_beyond():
    pose = (0.0, 0.0, 0.0)
    # B = (0.5, 5); a point 1.0 above B touches (d_wire <= r_wire), 1.001 does not
    assert hits(pose, np.array([[0.5, 6.0]]), diameter=D, length=T, thickness=R)
    assert not hits(pose, np.array([[0.5, 6.001]]), diameter=D, length=T, thickness=R)
    # a wire along the loop axis through the centre is 5 from every corner side: no hit
    wire = np.column_stack((np.linspace(-20, 20, 401), np.zeros(401)))
    assert not hits(pose, wire, diameter=D, length=T, thickness=R)
    # shift the loop 4.1 sideways: corners C, D at w = -5 come within 0.9 of the wire
    assert hits((0.0, 4.1, 0.0), wire, diameter=D, length=T, thickness=R)
    assert not hits((0.0, 3.9, 0.0), wire, diameter=D, length=T, thickness=R)


def test_rotated_loop_hits_a_straight_wire_when_turned_too_far():
    wire = np.column_stack((np.linspace(-20, 20, 4001), np.zeros(4001)))
    # corner (0.5, 5) rotated by phi is at height 0.5 sin(phi) + 5 cos(phi); hit when <= 1 (|phi| ~ 84 deg)
    phi_hit = [p for p in np.linspace(0, math.pi / 2, 200) if abs(0.5 * math.sin(p) - 5 * math.cos(p)) <= 1.0]
    first = phi_hit[0]
    assert hits((0.0, 0.0, first + 1e-3), wire, diameter=D, length=T, thickness=R)
    assert not hits((0.0, 0.0, first - 0.02), wire, diameter=D, length=T, thickness=R)


def test_progress_index_is_the_nearest_point_lowest_on_ties():
    wire = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    assert progress_index((1.2, 5.0), wire) == 1
    assert progress_index((1.5, 0.0), wire) == 1  # equidistant to 1 and 2
    assert progress_index((10.0, 0.0), wire) == 3


def test_goal_index_is_the_first_point_at_least_goal_away():
    wire = np.column_stack((np.arange(11.0), np.zeros(11)))
    assert goal_index(wire, 4.0) == 4
    assert goal_index(wire, 4.5) == 5
    assert goal_index(wire, 10.0) == 10
    assert goal_index(wire, 50.0) == 10  # never that far: the wire's end
    # a wire that goes away and comes back: the first crossing counts
    back = np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 0.0], [3.0, 1.0]])
    assert goal_index(back, 5.0) == 2
