"""Differential-drive kinematics: pure numpy functions, no Pymunk.

Conventions (docs/architecture.md): pose = (x, y, heading), heading CCW from +x, angles wrapped to
(-pi, pi]. Wheel speeds are the ground speeds of the left and right wheel contact points in m/s.
"""

from __future__ import annotations

import numpy as np

from formation.physics.epuck import AXLE_M, MAX_WHEEL_SPEED_M_S


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Wrap angles to (-pi, pi]; scalars stay scalars."""
    wrapped = np.pi - np.mod(np.pi - np.asarray(angle, dtype=np.float64), 2.0 * np.pi)
    return float(wrapped) if np.ndim(wrapped) == 0 else wrapped


def clip_wheel_speeds(
    v_left: np.ndarray | float, v_right: np.ndarray | float, max_speed: float = MAX_WHEEL_SPEED_M_S
) -> tuple[np.ndarray | float, np.ndarray | float]:
    """Clip each wheel speed to [-max_speed, max_speed] independently (as the e-puck firmware does)."""
    return np.clip(v_left, -max_speed, max_speed), np.clip(v_right, -max_speed, max_speed)


def wheels_to_twist(
    v_left: np.ndarray | float, v_right: np.ndarray | float, axle: float = AXLE_M
) -> tuple[np.ndarray | float, np.ndarray | float]:
    """(v_left, v_right) -> (v, omega): v = (v_l + v_r) / 2, omega = (v_r - v_l) / axle."""
    return (np.add(v_left, v_right)) / 2.0, (np.subtract(v_right, v_left)) / axle


def twist_to_wheels(
    v: np.ndarray | float, omega: np.ndarray | float, axle: float = AXLE_M
) -> tuple[np.ndarray | float, np.ndarray | float]:
    """(v, omega) -> (v_left, v_right), the inverse of `wheels_to_twist` (no clipping)."""
    half = np.multiply(omega, axle / 2.0)
    return np.subtract(v, half), np.add(v, half)


def chord_speed(v: np.ndarray | float, omega: np.ndarray | float, dt: float) -> np.ndarray | float:
    """Speed along the chord of the arc driven at constant (v, omega) for dt: v * sinc(omega dt / 2).

    Moving along the mid-period heading (heading + omega dt / 2) at this speed for dt lands exactly on
    the end point of the unicycle arc. ``numpy.sinc`` is the normalised sinc, hence the division by pi.
    """
    return np.multiply(v, np.sinc(np.multiply(omega, dt / (2.0 * np.pi))))


def unicycle_step(poses: np.ndarray, v: np.ndarray | float, omega: np.ndarray | float, dt: float) -> np.ndarray:
    """Exact pose after driving at constant (v, omega) for dt; poses (..., 3) -> new array (..., 3)."""
    poses = np.asarray(poses, dtype=np.float64)
    heading = poses[..., 2]
    mid = heading + np.multiply(omega, dt / 2.0)
    chord = chord_speed(v, omega, dt) * dt
    out = np.empty(np.broadcast_shapes(poses.shape, np.shape(mid) + (3,)))
    out[..., 0] = poses[..., 0] + chord * np.cos(mid)
    out[..., 1] = poses[..., 1] + chord * np.sin(mid)
    out[..., 2] = wrap_angle(heading + np.multiply(omega, dt))
    return out
