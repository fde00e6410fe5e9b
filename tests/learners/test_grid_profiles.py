"""Grid coders and the named profiles (sizes, index layout, wheel-speed centres)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from formation.learners import (
    DEFAULT_MAX_WHEEL_SPEED_M_S,
    PROFILES,
    GridCoder,
    LogTiling,
    OffsetGridCoder,
    Profile,
    UniformTiling,
    feature_index,
)


def test_grid_index_layout_brute_force() -> None:
    grid = GridCoder(UniformTiling(0.0, 3.0, 3), UniformTiling(0.0, 4.0, 4))
    for i0 in range(3):
        for i1 in range(4):
            x0, x1 = i0 + 0.5, i1 + 0.5
            assert grid.index(x0, x1) == i0 * 4 + i1
            assert grid.unravel(i0 * 4 + i1) == (i0, i1)
            assert grid.centre(i0 * 4 + i1) == (x0, x1)
    assert grid.n == 12 and grid.shape == (3, 4)
    centres = grid.centres
    assert centres.shape == (12, 2)
    np.testing.assert_array_equal(grid.indices(centres), np.arange(12))
    with pytest.raises(IndexError):
        grid.unravel(12)


def test_offset_grid_coder() -> None:
    base = GridCoder(UniformTiling(0.0, 4.0, 4), UniformTiling(0.0, 4.0, 4))
    single = OffsetGridCoder(base, 1)
    assert single.active(1.1, 2.9) == [base.index(1.1, 2.9)]
    coder = OffsetGridCoder(base, 4)
    assert coder.n == 64
    # copy t shifts dim 0 by (t/4) and dim 1 by (3t/4 mod 1) tile widths (width 1 here)
    expected = []
    for t in range(4):
        e0 = np.array([0.0, 1, 2, 3, 4]) + np.r_[0, [(t / 4) % 1] * 3, 0]
        e1 = np.array([0.0, 1, 2, 3, 4]) + np.r_[0, [(3 * t / 4) % 1] * 3, 0]
        i0 = int(np.searchsorted(e0[1:-1], 1.1, side="right"))
        i1 = int(np.searchsorted(e1[1:-1], 0.6, side="right"))
        expected.append(t * 16 + i0 * 4 + i1)
    assert coder.active(1.1, 0.6) == expected
    with pytest.raises(ValueError, match="n_tilings"):
        OffsetGridCoder(base, 0)


def test_profile_sizes() -> None:
    full, embedded = PROFILES["full"], PROFILES["embedded"]
    assert (full.n_states, full.n_actions, full.n_features) == (81, 49, 3969)
    assert (embedded.n_states, embedded.n_actions, embedded.n_features) == (25, 9, 225)
    assert full.state_coder().shape == (9, 9) and full.action_coder().shape == (7, 7)
    assert embedded.state_coder().shape == (5, 5) and embedded.action_coder().shape == (3, 3)
    assert feature_index(3, 5, 49) == 3 * 49 + 5


def test_profile_state_tilings_use_documented_defaults() -> None:
    coder = PROFILES["full"].state_coder()
    assert isinstance(coder.first, LogTiling) and isinstance(coder.second, LogTiling)
    np.testing.assert_allclose(coder.first.edges[[0, 4, 5, -1]], [-0.06, -0.005, 0.005, 0.06])
    np.testing.assert_allclose(coder.second.edges[[0, 4, 5, -1]], [-math.pi / 2, -0.05, 0.05, math.pi / 2])
    # zero error is the central cell; the pinned layout is i_distance * n_angle + i_angle
    assert coder.index(0.0, 0.0) == 4 * 9 + 4
    assert coder.index(0.059, -1.5) == 8 * 9 + 0


def test_wheel_speeds_are_tile_centres() -> None:
    v = DEFAULT_MAX_WHEEL_SPEED_M_S
    full = PROFILES["full"]
    width = 2 * v / 7
    assert full.wheel_speeds(0) == pytest.approx((-v + width / 2, -v + width / 2))
    assert full.wheel_speeds(6) == pytest.approx((-v + width / 2, v - width / 2))  # i_left 0, i_right 6
    assert full.wheel_speeds(7) == pytest.approx((-v + 1.5 * width, -v + width / 2))  # i_left 1, i_right 0
    assert full.wheel_speeds(24) == pytest.approx((0.0, 0.0))
    embedded = PROFILES["embedded"]
    assert embedded.wheel_speeds(5) == pytest.approx((0.0, 2 * v / 3))
    fast = Profile("fast", 5, 5, 3, max_wheel_speed_m_s=0.3)
    assert fast.wheel_speeds(8) == pytest.approx((0.2, 0.2))


def test_profile_rejects_impossible_log_tiling() -> None:
    with pytest.raises(ValueError, match="half_range"):
        Profile("bad", 9, 9, 7, distance_half_range_m=0.04)
