"""Error measures of each follower w.r.t. the robot in front: ground truth and from IR readings.

State of SPEC §5: distance error = centre-to-centre distance - optimal distance, angular error =
bearing of the robot in front relative to the follower's heading, in (-pi, pi], + = left (CCW).
``absolute_errors`` computes them from poses (ground truth, the poster's Fig. 2);
``estimate_from_readings`` estimates them from the 8 proximity distances alone with the pinned
algorithm documented in docs/sensors.md (the embedded runtime re-implements it exactly).
"""

import math
from collections.abc import Sequence

import numpy as np

from formation.physics.kinematics import wrap_angle
from formation.sensors.proximity import BODY_RADIUS_M, IR_BEARINGS_RAD, RANGE_M

FRONT_SENSORS = (0, 1, 2, 5, 6, 7)
"""Sensors used by the estimator: ps3/ps4 face backwards, where the follower behind is."""


def absolute_errors(poses: np.ndarray, optimal_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """Ground-truth (distance_error, angular_error), each (N-1,), of followers 1..N-1.

    Args:
        poses: (N, 3) poses ``(x, y, heading)``; robot i >= 1 follows robot i - 1.
        optimal_distance: centre-to-centre distance in m at which the distance error is 0.
    """
    poses = np.asarray(poses, dtype=np.float64)
    delta = poses[:-1, :2] - poses[1:, :2]  # follower -> robot in front
    distance = np.hypot(delta[:, 0], delta[:, 1])
    bearing = wrap_angle(np.arctan2(delta[:, 1], delta[:, 0]) - poses[1:, 2])
    return distance - optimal_distance, bearing


def estimate_from_readings(
    distances: np.ndarray,
    *,
    optimal_distance: float,
    bearings: Sequence[float] | np.ndarray = IR_BEARINGS_RAD,
    body_radius: float = BODY_RADIUS_M,
    range_m: float = RANGE_M,
    use: Sequence[int] = FRONT_SENSORS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Estimated (distance_error, angular_error, lost), each (F,), from (F, K) sensor distances.

    Pinned algorithm, over the sensors in ``use`` only (``inf`` = nothing seen):
    lost = no finite reading; a_k = 1 - d_k / range_m (0 for inf);
    distance = min_k d_k + 2 * body_radius; bearing = atan2(sum a_k sin b_k, sum a_k cos b_k),
    summed in the order of ``use`` starting from 0.0;
    distance_error = distance - optimal_distance, angular_error = bearing; both 0.0 where lost.
    """
    d = np.asarray(distances, dtype=np.float64)
    nearest = np.full(d.shape[0], np.inf)
    s = np.zeros(d.shape[0])
    c = np.zeros(d.shape[0])
    for k in use:  # in sensor index order, with math.sin/cos: bit-identical to embedded/
        nearest = np.minimum(nearest, d[:, k])
        a = np.maximum(1.0 - d[:, k] / range_m, 0.0)  # inf -> 0
        s = s + a * math.sin(bearings[k])
        c = c + a * math.cos(bearings[k])
    lost = ~np.isfinite(nearest)
    distance_error = np.where(lost, 0.0, nearest + 2.0 * body_radius - optimal_distance)
    # math.atan2, not np.arctan2: numpy's differs from libm by an ulp at times.
    bearing = np.array([math.atan2(y, x) for y, x in zip(s.tolist(), c.tolist())])
    angular_error = np.where(lost, 0.0, bearing)
    return distance_error, angular_error, lost
