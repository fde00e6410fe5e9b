"""The leader: a "statistical line follower" (SPEC §4) that steers from its 3 floor sensors only.

Steering: the line's lateral position in the robot frame is estimated from the 3 readings
g = (left, centre, right) at lateral offsets (+d, 0, -d) as their centroid

    y_line = d (g_left - g_right) / (g_left + g_centre + g_right),

and the leader turns toward the look-ahead point (L, y_line) with the pure-pursuit curvature
kappa = 2 y_line / (L^2 + y_line^2), omega = v kappa. On a straight line this gives the lateral error
dynamics z'' + (2 v / L) z' + (2 v^2 / L^2) z = 0: damping ratio 1/sqrt(2) at any speed. When no
sensor sees the line (sum of readings below ``lost_threshold``) the leader turns toward the side where it
saw the line last.

Speed: an Ornstein-Uhlenbeck process sampled exactly at the control period (mean reversion time
``speed_time_constant_s``, stationary standard deviation ``speed_std_m_s``) around the middle of
[``min_speed_m_s``, ``max_speed_m_s``] and clipped to that interval. If the turn would need a wheel
faster than the e-puck limit, both wheels are scaled down together so the curvature is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from formation.jit import kernel
from formation.physics.epuck import AXLE_M, FLOOR_SENSOR_FORWARD_M, FLOOR_SENSOR_LATERAL_M, MAX_WHEEL_SPEED_M_S


@dataclass(frozen=True)
class LeaderConfig:
    """Parameters of the statistical line follower (SI units)."""

    min_speed_m_s: float = 0.03
    """Lower bound of the random forward speed."""
    max_speed_m_s: float = 0.08
    """Upper bound of the random forward speed."""
    speed_time_constant_s: float = 2.0
    """Mean reversion time of the speed's Ornstein-Uhlenbeck process."""
    speed_std_m_s: float = 0.015
    """Stationary standard deviation of the speed process before clipping."""
    control_period_s: float = 0.05
    """Time between two `Leader.command` calls (the world's control period)."""
    lookahead_m: float = FLOOR_SENSOR_FORWARD_M
    """Pure-pursuit look-ahead: the forward offset of the floor sensors."""
    sensor_spacing_m: float = FLOOR_SENSOR_LATERAL_M[0]
    """Lateral offset of the left (and, mirrored, the right) floor sensor."""
    lost_threshold: float = 0.05
    """The line counts as lost when the 3 readings sum to less than this."""
    lost_turn_rate_rad_s: float = 1.5
    """Turn rate toward the side the line was last seen on while it is lost."""
    axle_m: float = AXLE_M
    """Distance between the wheels."""
    max_wheel_speed_m_s: float = MAX_WHEEL_SPEED_M_S
    """Wheel speed limit; turns are scaled down to respect it."""

    def __post_init__(self) -> None:
        if not 0 <= self.min_speed_m_s <= self.max_speed_m_s <= self.max_wheel_speed_m_s:
            raise ValueError("need 0 <= min_speed_m_s <= max_speed_m_s <= max_wheel_speed_m_s")
        if not (self.speed_time_constant_s > 0 and self.speed_std_m_s >= 0 and self.control_period_s > 0):
            raise ValueError("speed_time_constant_s and control_period_s must be > 0, speed_std_m_s >= 0")

    @property
    def mean_speed_m_s(self) -> float:
        """Mean of the speed process: the middle of the bounds."""
        return 0.5 * (self.min_speed_m_s + self.max_speed_m_s)


def line_position(readings: np.ndarray | tuple[float, float, float], sensor_spacing: float) -> float:
    """Centroid estimate of the line's lateral position (+ = left) from (left, centre, right) readings."""
    left, centre, right = (float(value) for value in readings)
    total = left + centre + right
    return sensor_spacing * (left - right) / total if total > 0 else 0.0


class Leader:
    """Line follower with a random speed; call `reset` once, then `command` once per control period."""

    def __init__(self, config: LeaderConfig | None = None) -> None:
        self.config = config if config is not None else LeaderConfig()
        cfg = self.config
        self._decay = math.exp(-cfg.control_period_s / cfg.speed_time_constant_s)
        self._kick = cfg.speed_std_m_s * math.sqrt(1.0 - self._decay**2)
        self.speed_m_s = cfg.mean_speed_m_s
        self._last_side = 1.0
        self._constants = self._pack()

    def reset(self, rng: np.random.Generator) -> None:
        """Draw the initial speed uniformly within the bounds; forget the last seen side."""
        cfg = self.config
        self.speed_m_s = float(rng.uniform(cfg.min_speed_m_s, cfg.max_speed_m_s))
        self._last_side = 1.0

    def get_state(self) -> dict[str, float]:
        """The leader's memory (current speed, side the line was last seen on), for checkpoints."""
        return {"speed_m_s": self.speed_m_s, "last_side": self._last_side}

    def set_state(self, state: dict[str, float]) -> None:
        """Restore what `get_state` returned."""
        self.speed_m_s = float(state["speed_m_s"])
        self._last_side = float(state["last_side"])

    def command(self, readings: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
        """Wheel speeds (v_left, v_right) in m/s for the next period from the 3 floor readings."""
        left, centre, right = readings.tolist() if isinstance(readings, np.ndarray) else map(float, readings)
        v_left, v_right, self.speed_m_s, self._last_side = leader_wheels(
            self.speed_m_s, self._last_side, left, centre, right, float(rng.standard_normal()), self.constants
        )
        return v_left, v_right

    @property
    def constants(self) -> np.ndarray:
        """The parameters `leader_wheels` takes, packed in its order (read-only)."""
        return self._constants

    def _pack(self) -> np.ndarray:
        cfg = self.config
        packed = np.array([
            cfg.mean_speed_m_s, self._decay, self._kick, cfg.min_speed_m_s, cfg.max_speed_m_s, cfg.lost_threshold,
            cfg.lost_turn_rate_rad_s, cfg.sensor_spacing_m, cfg.lookahead_m**2, cfg.axle_m, cfg.max_wheel_speed_m_s,
            2.0,
        ])
        packed.flags.writeable = False
        return packed


@kernel
def leader_wheels(speed, last_side, left, centre, right, normal, constants):
    """One `Leader.command` given its standard normal draw: returns (v_left, v_right, the new
    speed, the new last-seen side). `constants` = `Leader.constants`: mean speed, decay, kick,
    min and max speed, lost threshold, lost turn rate, sensor spacing, look-ahead squared, axle,
    wheel limit, 2.0.

    The square of y_line is `math.pow(y_line, 2.0)` with the 2.0 read from `constants`, so the
    compiler cannot turn it into y_line * y_line: this was CPython's `y_line**2`, which is libm's
    pow, and pow(y, 2) differs from y * y in the last bit for about 1 in 1000 values; the leader's
    path (and every number measured with it) stays the same.
    """
    mean, decay, kick = constants[0], constants[1], constants[2]
    speed = mean + (speed - mean) * decay + kick * normal
    speed = min(max(speed, constants[3]), constants[4])
    total = left + centre + right
    if total < constants[5]:
        omega = last_side * constants[6]
    else:
        y_line = constants[7] * (left - right) / total if total > 0 else 0.0  # `line_position`
        if y_line != 0.0:
            last_side = math.copysign(1.0, y_line)
        omega = speed * 2.0 * y_line / (constants[8] + math.pow(y_line, constants[11]))
    half = omega * constants[9] / 2.0
    v_left, v_right = speed - half, speed + half
    peak = max(abs(v_left), abs(v_right))
    if peak > constants[10]:
        scale = constants[10] / peak
        v_left, v_right = v_left * scale, v_right * scale
    return v_left, v_right, speed, last_side
