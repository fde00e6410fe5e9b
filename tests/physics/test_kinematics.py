import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from formation.physics.epuck import AXLE_M, MAX_WHEEL_SPEED_M_S
from formation.physics.kinematics import (
    chord_speed,
    clip_wheel_speeds,
    twist_to_wheels,
    unicycle_step,
    wheels_to_twist,
    wrap_angle,
)


def test_wrap_angle_range_and_values():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)  # (-pi, pi]: -pi maps to +pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(0.25) == pytest.approx(0.25)
    angles = np.random.default_rng(1).uniform(-50, 50, 1000)
    wrapped = wrap_angle(angles)
    assert np.all(wrapped > -math.pi) and np.all(wrapped <= math.pi)
    # same direction: cos and sin unchanged
    assert np.allclose(np.cos(wrapped), np.cos(angles)) and np.allclose(np.sin(wrapped), np.sin(angles))
    assert isinstance(wrap_angle(7.0), float)


def test_wheels_twist_round_trip_and_hand_values():
    v, omega = wheels_to_twist(0.02, 0.08)
    assert v == pytest.approx(0.05) and omega == pytest.approx(0.06 / AXLE_M)
    left, right = np.array([0.1, -0.03, 0.0]), np.array([0.05, 0.03, 0.0])
    back = twist_to_wheels(*wheels_to_twist(left, right))
    assert np.allclose(back[0], left) and np.allclose(back[1], right)


def test_clip_wheel_speeds_each_wheel_independently():
    left, right = clip_wheel_speeds(np.array([1.0, -1.0, 0.05]), np.array([0.05, 0.2, -0.2]))
    assert np.allclose(left, [MAX_WHEEL_SPEED_M_S, -MAX_WHEEL_SPEED_M_S, 0.05])
    assert np.allclose(right, [0.05, MAX_WHEEL_SPEED_M_S, -MAX_WHEEL_SPEED_M_S])


def _euler(pose, v, omega, dt, n=20000):
    """Independent reference: many tiny forward-Euler steps of the unicycle ODE."""
    x, y, h = pose
    h_step = dt / n
    for _ in range(n):
        x += v * math.cos(h) * h_step
        y += v * math.sin(h) * h_step
        h += omega * h_step
    return np.array([x, y, wrap_angle(h)])


@pytest.mark.parametrize("v, omega", [(0.1, 0.0), (0.05, 2.0), (-0.08, -3.0), (0.0, 4.0)])
def test_unicycle_step_matches_fine_integration(v, omega):
    pose = np.array([0.1, -0.2, 2.5])
    exact = unicycle_step(pose, v, omega, 0.5)
    assert np.allclose(exact, _euler(pose, v, omega, 0.5), atol=1e-5)


def test_unicycle_step_hand_values_and_broadcasting():
    # quarter circle of radius 1 starting at the origin heading +x: ends at (1, 1) heading +y
    end = unicycle_step(np.array([0.0, 0.0, 0.0]), math.pi / 2, math.pi / 2, 1.0)
    assert np.allclose(end, [1.0, 1.0, math.pi / 2])
    poses = np.zeros((3, 3))
    out = unicycle_step(poses, np.array([0.1, 0.2, 0.0]), np.array([0.0, 0.0, 1.0]), 2.0)
    assert np.allclose(out, [[0.2, 0.0, 0.0], [0.4, 0.0, 0.0], [0.0, 0.0, 2.0]])


def test_chord_speed_is_chord_length_over_time():
    # arc of radius r, angle a: chord 2 r sin(a/2); r = v / omega, a = omega dt
    v, omega, dt = 0.1, 3.0, 0.4
    assert chord_speed(v, omega, dt) * dt == pytest.approx(2 * (v / omega) * math.sin(omega * dt / 2))
    assert chord_speed(0.1, 0.0, 0.4) == pytest.approx(0.1)

_finite = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(x=_finite, y=_finite, h=st.floats(-10, 10), v=st.floats(-0.2, 0.2), omega=st.floats(-6, 6),
       dt=st.floats(0.001, 1.0))  # fmt: skip
def test_unicycle_step_composes(x, y, h, v, omega, dt):
    """Constant (v, omega) for dt equals two halves: a property of the exact flow, not of any scheme."""
    pose = np.array([x, y, h])
    whole = unicycle_step(pose, v, omega, dt)
    halves = unicycle_step(unicycle_step(pose, v, omega, dt / 2), v, omega, dt / 2)
    assert np.allclose(whole[:2], halves[:2], atol=1e-12)
    assert abs(wrap_angle(whole[2] - halves[2])) < 1e-9
