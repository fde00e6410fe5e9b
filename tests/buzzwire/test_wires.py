"""Wire sets of App. B, end walls, the validation set and the four-left-corners wire."""

import math

import numpy as np
import pytest

from buzzwire.geometry import goal_index
from buzzwire.wires import (
    FOUR_LEFT_CORNERS_VERTICES,
    MAX_ROTATION_RAD,
    WIRES,
    corner_shape,
    end_walls,
    four_left_corners,
    resample_polyline,
    rotate,
    sample_wire,
    sine_shape,
    validation_wires,
)


def test_sine_shape_follows_b2():
    wire = sine_shape(100.0, 1001, 7.0, 0.015)
    assert wire[:, 0] == pytest.approx(np.linspace(0, 100, 1001))
    assert wire[250, 1] == pytest.approx(7.0 * math.sin(2 * math.pi * 0.015 * 25.0))


def test_corner_shape_follows_b5():
    wire = corner_shape(100.0, 101, -1.0)
    # g: -x up to 25, x - 50 up to 75, 100 - x after; y = b g(x) with b = -1
    assert wire[10, 1] == pytest.approx(10.0)
    assert wire[25, 1] == pytest.approx(25.0)
    assert wire[50, 1] == pytest.approx(0.0)
    assert wire[75, 1] == pytest.approx(-25.0)
    assert wire[100, 1] == pytest.approx(0.0)


def test_rotation_is_b6_and_keeps_distances():
    points = np.array([[1.0, 0.0], [0.0, 2.0]])
    rotated = rotate(points, math.pi / 2)
    # [[cos, sin], [-sin, cos]] at 90 deg maps (1, 0) -> (0, -1) and (0, 2) -> (2, 0)
    assert rotated == pytest.approx(np.array([[0.0, -1.0], [2.0, 0.0]]))


def test_sampled_sine_wires_respect_amplitude_and_frequency_ranges():
    rng = np.random.default_rng(5)
    for _ in range(50):
        wire = sample_wire(rng, "sine", goal=100.0, n_points=2001, amp_max=20.0, n_waves_max=2.0, max_rotation=0.0)
        assert wire.shape == (2001, 2) and np.allclose(wire[0], 0.0)
        assert wire[:, 0] == pytest.approx(np.linspace(0, 100, 2001))
        assert np.abs(wire[:, 1]).max() <= 20.0
        # f in [1/100, 2/100]: between 1 and 2 periods, i.e. 2 to 4 half waves over [0, 100]
        signs = np.sign(wire[1:-1, 1])
        half_waves = 1 + np.count_nonzero(signs[1:] != signs[:-1])
        assert 2 <= half_waves <= 4


def test_rotation_angle_stays_in_range():
    # a corner wire ends at distance goal on its rotated baseline: its direction is -alpha
    rng = np.random.default_rng(9)
    angles = []
    for _ in range(200):
        wire = sample_wire(rng, "corner", goal=100.0, n_points=101)
        angles.append(math.atan2(wire[-1, 1], wire[-1, 0]))
    angles = np.array(angles)
    assert np.all(np.abs(angles) <= MAX_ROTATION_RAD + 1e-12)
    assert angles.min() < -0.6 * MAX_ROTATION_RAD and angles.max() > 0.6 * MAX_ROTATION_RAD


def test_switched_mixes_sine_and_corner_wires_by_percent_sine():
    rng = np.random.default_rng(0)
    wires = [sample_wire(rng, "switched", n_points=101, percent_sine=0.75) for _ in range(400)]
    # corner wires are piecewise straight: second differences vanish except at the two corners
    corner = [np.sum(np.linalg.norm(np.diff(w, 2, axis=0), axis=1) > 1e-9) <= 2 for w in wires]
    share_sine = 1.0 - np.mean(corner)
    assert 0.68 < share_sine < 0.82  # 0.75 +- 3.5 sigma of a binomial(400)
    with pytest.raises(ValueError):
        sample_wire(rng, "zigzag")


def test_end_walls_are_perpendicular_segments_beyond_both_ends():
    wire = np.column_stack((np.linspace(0, 10, 11), np.zeros(11)))
    walls = end_walls(wire, 10, gap=2.5, half_length=11.0)
    start, end = walls[:5], walls[5:]
    assert start[:, 0] == pytest.approx(np.full(5, -2.5))
    assert np.sort(start[:, 1]) == pytest.approx(np.linspace(-11, 11, 5))
    assert np.sort(end[:, 1]) == pytest.approx(np.linspace(-11, 11, 5))
    assert end[:, 0] == pytest.approx(np.full(5, 12.5))
    assert end_walls(wire, 0, 2.5, 11.0).shape == (0, 2)
    with pytest.raises(ValueError):
        end_walls(wire, 2, 2.5, 11.0)


def test_validation_set_is_fixed_by_its_seed_and_prefix_stable():
    first = validation_wires(5, amp_max=20.0)
    again = validation_wires(5, amp_max=20.0)
    longer = validation_wires(8, amp_max=20.0)
    other = validation_wires(5, seed=1, amp_max=20.0)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert all(np.array_equal(a, b) for a, b in zip(first, longer[:5], strict=True))
    assert not all(np.array_equal(a, b) for a, b in zip(first, other, strict=True))


def headings(vertices):
    d = np.diff(vertices, axis=0)
    return np.arctan2(d[:, 1], d[:, 0])


def test_four_left_corners_has_four_90_degree_left_turns():
    turns = np.diff(np.unwrap(headings(FOUR_LEFT_CORNERS_VERTICES)))
    assert turns == pytest.approx(np.full(4, math.pi / 2))
    wire = four_left_corners()
    assert np.allclose(wire[0], 0.0)
    spacing = np.linalg.norm(np.diff(wire, axis=0), axis=1)
    assert spacing.max() <= 0.1 + 1e-9 and spacing.min() > 0.09
    assert WIRES["four_left_corners"]().shape == wire.shape


def test_four_left_corners_goal_lies_after_the_last_corner():
    wire = four_left_corners()
    i_goal = goal_index(wire, 100.0)
    assert np.linalg.norm(wire[i_goal]) >= 100.0
    arc_last_corner = np.sum(np.linalg.norm(np.diff(FOUR_LEFT_CORNERS_VERTICES[:-1], axis=0), axis=1))
    assert i_goal * 0.1 > arc_last_corner + 100.0  # well along the final leg


def test_four_left_corners_is_not_in_the_training_sets():
    # training wires turn at most twice, and a corner wire turns once each way; this one turns left 4 times
    rng = np.random.default_rng(2)
    for _ in range(100):
        wire = sample_wire(rng, "corner", n_points=1001)
        turns = np.diff(np.unwrap(headings(wire)))
        big = turns[np.abs(turns) > 0.1]
        assert len(big) == 2 and big[0] * big[1] < 0


def test_four_left_corners_parallel_legs_leave_room_for_the_loop():
    # every pair of non-adjacent legs is at least twice the loop diameter apart
    wire = resample_polyline(FOUR_LEFT_CORNERS_VERTICES, 0.5)
    legs = [resample_polyline(FOUR_LEFT_CORNERS_VERTICES[k : k + 2], 0.5) for k in range(5)]
    for i in range(5):
        for j in range(i + 2, 5):
            gaps = np.linalg.norm(legs[i][:, None, :] - legs[j][None, :, :], axis=2)
            assert gaps.min() >= 20.0 - 1e-9
    assert len(wire) > 0
