"""The follower reward (SPEC §7; our decision, the poster gives none), a pure function.

    r = w_cell * [state in the optimal tile]
        - w_distance * min(|distance error| / distance_range, 1)
        - w_angle * min(|angular error| / angle_range, 1)
        - w_lost * [declared lost this step] - w_collision * [contact this step]

Highest (w_cell) in the optimal cell, falling with both errors, penalised for losing the
robot in front and for collisions. Weights come from the scenario's `reward` section.
`reward_of` is the same for one follower, compiled (`formation.jit`) for the env's step.
"""

from __future__ import annotations

import numpy as np

from formation.jit import kernel


def follower_reward(
    distance_error: np.ndarray,
    angular_error: np.ndarray,
    in_optimal_cell: np.ndarray,
    lost: np.ndarray,
    collided: np.ndarray,
    *,
    w_cell: float,
    w_distance: float,
    w_angle: float,
    w_lost: float,
    w_collision: float,
    distance_range: float,
    angle_range: float,
) -> np.ndarray:
    """Reward per follower; every argument is an array over followers (or a scalar)."""
    distance_term = np.minimum(np.abs(distance_error) / distance_range, 1.0)
    angle_term = np.minimum(np.abs(angular_error) / angle_range, 1.0)
    return (
        w_cell * np.asarray(in_optimal_cell, float)
        - w_distance * distance_term
        - w_angle * angle_term
        - w_lost * np.asarray(lost, float)
        - w_collision * np.asarray(collided, float)
    )


@kernel
def reward_of(distance_error, angular_error, in_optimal_cell, lost, collided,
              w_cell, w_distance, w_angle, w_lost, w_collision, distance_range, angle_range):
    """`follower_reward` of one follower (scalars), the same operations in the same order."""
    distance_term = min(abs(distance_error) / distance_range, 1.0)
    angle_term = min(abs(angular_error) / angle_range, 1.0)
    cell = 1.0 if in_optimal_cell else 0.0
    lost_term = 1.0 if lost else 0.0
    collided_term = 1.0 if collided else 0.0
    return (w_cell * cell - w_distance * distance_term - w_angle * angle_term
            - w_lost * lost_term - w_collision * collided_term)
