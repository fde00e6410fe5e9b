"""The reward the robot computes for itself when it keeps learning (parameters in the weights file).

    r = -lost_penalty                                                   when the robot in front is lost
    r = -(distance_weight_per_m |distance_error| + angle_weight_per_rad |angular_error|)   otherwise

Highest (0) at zero error, falling linearly with both absolute errors, and a loss costs
`lost_penalty` (>= 0). The transition into a lost state is terminal (gamma = 0).
"""

from __future__ import annotations


def reward(
    distance_error: float,
    angular_error: float,
    lost: bool,
    *,
    distance_weight_per_m: float,
    angle_weight_per_rad: float,
    lost_penalty: float,
) -> float:
    """Reward of arriving in a state with these errors (see the module docstring)."""
    if lost:
        return -lost_penalty
    return -(distance_weight_per_m * abs(distance_error) + angle_weight_per_rad * abs(angular_error))
