"""Feature geometry and one-hot encoding (thesis Fig. 4.4) on hand-made poses."""

import math

import numpy as np
import pytest

from buzzwire.features import (
    LoopFeatures,
    angle_bin,
    circle_bin,
    edge_crossing,
    encode,
    line_bin,
    linked_segments,
    loop_features,
    roi_point,
)
from buzzwire.geometry import to_loop_frame

D, T, RHO = 10.0, 1.0, 5.0
STRAIGHT = np.column_stack((np.linspace(0.0, 100.0, 1001), np.zeros(1001)))


def features_at(pose, wire=STRAIGHT, progress=None, roi_end="last_point"):
    u, w = to_loop_frame(wire[:, 0], wire[:, 1], pose)
    index = np.arange(len(wire))
    if progress is None:
        progress = int(np.argmin(u * u + w * w))
    return loop_features(u, w, index, theta=pose[2], progress=progress, diameter=D, length=T, distance_roi=RHO,
                         roi_end=roi_end)


def test_centred_loop_on_a_straight_wire():
    f = features_at((50.0, 0.0, 0.0))
    assert f.d_bd == pytest.approx(5.0) and f.d_ac == pytest.approx(5.0)
    assert f.phi == pytest.approx(0.0) and f.roi_point == pytest.approx((5.0, 0.0))


def test_lateral_offset_moves_both_crossings_towards_the_right_end():
    # loop 2 to the left of the wire (y = +2): the wire is at w = -2, i.e. 7 from A and B
    f = features_at((50.0, 2.0, 0.0))
    assert f.d_bd == pytest.approx(7.0) and f.d_ac == pytest.approx(7.0)
    # I4: u^2 + 4 = 25 -> (sqrt 21, -2)
    assert f.roi_point == pytest.approx((math.sqrt(21.0), -2.0))
    assert f.phi == pytest.approx(math.atan2(-2.0, math.sqrt(21.0)))


def test_rotated_loop_hand_computation():
    th = 0.3
    f = features_at((50.0, 0.0, th))
    # wire point (50 + s, 0) -> u = s cos th, w = -s sin th; front edge u = 0.5 at w = -0.5 tan th
    assert f.d_bd == pytest.approx(5.0 + 0.5 * math.tan(th), abs=1e-9)
    assert f.d_ac == pytest.approx(5.0 - 0.5 * math.tan(th), abs=1e-9)
    assert f.phi == pytest.approx(-th, abs=1e-9)
    assert f.theta == th


def test_no_back_crossing_at_the_start():
    # the wire begins at the loop centre: nothing crosses the back edge u = -0.5
    f = features_at((0.0, 0.0, 0.0))
    assert f.d_ac is None and f.d_bd == pytest.approx(5.0)
    bits = encode(f, diameter=D, n_enc_line=9, n_enc_circle=21, n_enc_angle=11)
    assert bits[9:18].sum() == 0 and bits.sum() == 3


def test_corner_ahead_bends_phi_to_the_left():
    # wire east to (10, 0) then north; loop at (7, 0) heading east: circle radius 5 meets x = 10 at y = 4
    east = np.column_stack((np.linspace(0, 10, 101), np.zeros(101)))
    north = np.column_stack((np.full(100, 10.0), np.linspace(0.1, 10, 100)))
    f = features_at((7.0, 0.0, 0.0), np.concatenate((east, north)))
    assert f.roi_point == pytest.approx((3.0, 4.0), abs=1e-9)
    assert f.phi == pytest.approx(math.atan2(4.0, 3.0))


def test_wire_leaving_behind_clips_phi_and_end_inside_uses_the_last_point():
    # after a corner behind the centre the wire leaves the disc behind-left: phi saturates at +pi/2
    east = np.column_stack((np.linspace(0, 10, 101), np.zeros(101)))
    north = np.column_stack((np.full(100, 10.0), np.linspace(0.1, 10, 100)))
    f = features_at((11.0, 0.0, 0.0), np.concatenate((east, north)))
    assert f.roi_point == pytest.approx((-1.0, math.sqrt(24.0)), abs=1e-9)
    assert f.phi == math.pi / 2
    # the wire ends 2 ahead of the centre: I4 is its last point
    f = features_at((98.0, 0.0, 0.0))
    assert f.roi_point == pytest.approx((2.0, 0.0))


def test_extended_end_continues_the_last_segment_to_the_circle():
    # the wire ends 2 ahead and 0.5 to the right: last point (2, -0.5), phi = -14 deg; continued
    # east it leaves the circle of radius 5 at (sqrt(25 - 0.25), -0.5), phi = -5.7 deg
    f = features_at((98.0, 0.5, 0.0))
    assert f.roi_point == pytest.approx((2.0, -0.5))
    f = features_at((98.0, 0.5, 0.0), roi_end="extended")
    assert f.roi_point == pytest.approx((math.sqrt(24.75), -0.5))
    assert f.phi == pytest.approx(math.atan2(-0.5, math.sqrt(24.75)))
    # a diagonal last segment (heading 45 deg) continued: the point on the circle along it
    diagonal = np.column_stack((np.linspace(0.0, 10.0, 101), np.linspace(0.0, 10.0, 101)))
    f = features_at((9.0, 9.0, 0.0), diagonal, roi_end="extended")
    end = np.array((1.0, 1.0))  # the last point in the loop frame; along (1, 1) / sqrt 2 to radius 5
    s = -math.sqrt(2.0) + math.sqrt(2.0 + 25.0 - 2.0)
    assert f.roi_point == pytest.approx(tuple(end + s * np.array((1.0, 1.0)) / math.sqrt(2.0)))
    # still inside the disc's wire: no difference from the default
    assert features_at((50.0, 0.5, 0.0), roi_end="extended") == features_at((50.0, 0.5, 0.0))


def test_edge_crossing_picks_the_segment_nearest_the_progress_index():
    # a zigzag crossing u = 0 three times, at w = 1, 2, 3 (segments 0, 2, 4)
    u = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0])
    w = np.array([1.0, 1.0, 2.0, 2.0, 3.0, 3.0])
    index = np.arange(6)
    linked = linked_segments(index)
    assert edge_crossing(u, w, index, linked, 0.0, 5.0, progress=0) == pytest.approx(1.0)
    assert edge_crossing(u, w, index, linked, 0.0, 5.0, progress=3) == pytest.approx(2.0)
    assert edge_crossing(u, w, index, linked, 0.0, 5.0, progress=5) == pytest.approx(3.0)
    assert edge_crossing(u, w, index, linked, 0.0, 1.5, progress=5) == pytest.approx(1.0)  # |w| <= 1.5 only
    # a gap in the indices is not a segment
    gap = np.array([0, 1, 2, 7, 8, 9])
    assert edge_crossing(u, w, gap, linked_segments(gap), 0.0, 5.0, progress=3) == pytest.approx(1.0)


def test_roi_point_starts_at_the_progress_index():
    # wire crosses the circle behind (index 0 -> 1, leaving) and ahead (2 -> 3)
    u = np.array([-6.0, -1.0, 1.0, 6.0])
    w = np.zeros(4)
    index = np.arange(4)
    assert roi_point(u, w, index, linked_segments(index), 5.0, progress=1) == pytest.approx((5.0, 0.0))
    assert roi_point(u, w, index, linked_segments(index), 5.0, progress=0) == pytest.approx((-6.0, 0.0))


def test_bins_hand_cases():
    assert [line_bin(x, 10.0, 9) for x in (0.0, 10 / 9 - 1e-9, 10 / 9, 5.0, 10.0, 11.0)] == [0, 0, 1, 4, 8, 8]
    assert circle_bin(-math.pi, 21) == 0 and circle_bin(math.pi, 21) == 0  # pi and -pi are one direction
    assert circle_bin(0.0, 21) == 10 and circle_bin(math.pi - 1e-9, 21) == 20
    assert [angle_bin(a, 11) for a in (-math.pi / 2, 0.0, math.pi / 2)] == [0, 5, 10]


def test_encode_layout_and_out_buffer():
    f = LoopFeatures(d_bd=0.2, d_ac=9.9, theta=0.0, phi=math.pi / 2, roi_point=(0.0, 5.0))
    bits = encode(f, diameter=D, n_enc_line=9, n_enc_circle=21, n_enc_angle=11)
    assert bits.dtype == np.int8 and bits.shape == (50,)
    assert list(np.flatnonzero(bits)) == [0, 9 + 8, 18 + 10, 39 + 10]
    out = np.ones(50, dtype=np.int8)
    assert encode(f, diameter=D, n_enc_line=9, n_enc_circle=21, n_enc_angle=11, out=out) is out
    assert np.array_equal(out, bits)
