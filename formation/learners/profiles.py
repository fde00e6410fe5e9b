"""Named tiling profiles: log state grid x uniform (left, right) wheel-speed action grid.

`full` = 9x9 log state x 7x7 uniform action (3969 features); `embedded` = 5x5 x 3x3 (225).
Features are one-hot: `feature_index = state_index * n_actions + action_index`
(docs/architecture.md, "Tilings and features").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from formation.learners.grid import GridCoder
from formation.learners.tilings import LogTiling, UniformTiling

DEFAULT_MAX_WHEEL_SPEED_M_S = 0.128
"""Pinned e-puck maximum wheel speed (docs/architecture.md); kept local so learners import only numpy."""


@dataclass(frozen=True)
class Profile:
    """Tiling sizes and ranges of one learner profile."""

    name: str
    """Profile name (`full`, `embedded`, or a custom one)."""
    n_distance: int
    """Log tiles of the distance error."""
    n_angle: int
    """Log tiles of the angular error."""
    n_wheel: int
    """Uniform tiles per wheel speed (the action grid is n_wheel x n_wheel)."""
    distance_half_range_m: float = 0.06
    """Distance-error half-range R: errors beyond ±R clamp to the outer tiles (m)."""
    distance_finest_width_m: float = 0.01
    """Width of the finest distance-error tile(s) around zero error (m)."""
    angle_half_range_rad: float = math.pi / 2
    """Angular-error half-range R (rad)."""
    angle_finest_width_rad: float = 0.1
    """Width of the finest angular-error tile(s) around zero error (rad)."""
    max_wheel_speed_m_s: float = DEFAULT_MAX_WHEEL_SPEED_M_S
    """Action tiling covers [-v_max, v_max] for each wheel (m/s)."""

    def __post_init__(self) -> None:
        self.state_coder()  # validates the log tilings (clear ValueError if g > 1 is impossible)
        self.action_coder()

    @property
    def n_states(self) -> int:
        """Number of state tiles."""
        return self.n_distance * self.n_angle

    @property
    def n_actions(self) -> int:
        """Number of action tiles."""
        return self.n_wheel * self.n_wheel

    @property
    def n_features(self) -> int:
        """Number of one-hot (state, action) features."""
        return self.n_states * self.n_actions

    def state_coder(self) -> GridCoder:
        """Log grid over (distance_error, angular_error), both centred on zero."""
        return GridCoder(
            LogTiling(self.n_distance, 0.0, self.distance_half_range_m, self.distance_finest_width_m),
            LogTiling(self.n_angle, 0.0, self.angle_half_range_rad, self.angle_finest_width_rad),
        )

    def action_coder(self) -> GridCoder:
        """Uniform grid over (left, right) wheel speeds in [-v_max, v_max]^2."""
        v = self.max_wheel_speed_m_s
        wheel = UniformTiling(-v, v, self.n_wheel)
        return GridCoder(wheel, wheel)

    def wheel_speeds(self, action_index: int) -> tuple[float, float]:
        """(left, right) wheel speeds (m/s) at the centre of an action tile."""
        return self.action_coder().centre(action_index)


def feature_index(state_index: int, action_index: int, n_actions: int) -> int:
    """One-hot feature index of (state tile, action tile)."""
    return state_index * n_actions + action_index


PROFILES: dict[str, Profile] = {
    "full": Profile("full", n_distance=9, n_angle=9, n_wheel=7),
    "embedded": Profile("embedded", n_distance=5, n_angle=5, n_wheel=3),
}
"""Named presets (SPEC §5)."""
