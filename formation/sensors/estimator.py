"""Error measures of each follower w.r.t. the robot in front: ground truth and from IR readings.

State of SPEC §5: distance error = centre-to-centre distance - optimal distance, angular error =
bearing of the robot in front relative to the follower's heading, in (-pi, pi], + = left (CCW).
``absolute_errors`` computes them from poses (ground truth, the poster's Fig. 2);
``estimate_from_readings`` estimates them from the 8 proximity distances alone with estimator v2
(geometric inversion of the cone model, docs/sensors.md) for a batch of readings, through the
compiled kernel the env runs (`formation.sensors.kernels.estimate_into`); ``embedded/estimator.py``
is the robot's stdlib implementation, held to 1e-12 by parity tests.
"""

from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from formation.physics.kinematics import wrap_angle
from formation.sensors.kernels import SensingKernels
from formation.sensors.proximity import APERTURE_RAD, BODY_RADIUS_M, IR_BEARINGS_RAD, RANGE_M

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
    aperture_rad: float = APERTURE_RAD,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Estimated (distance_error, angular_error, lost), each (F,), from (F, K) sensor distances.

    Estimator v2 (docs/sensors.md; ``embedded/estimator.py`` states it step by step, parity 1e-12):
    the centre of the robot in front is where the constraint circles of two adjacent sensors
    that both see it intersect (centre inside the cone: ``|c - o_k| = d_k + r``; outside: the
    cone's facing edge ray enters the disc at ``d_k``), the first consistent candidate of the pair
    with the smallest ``d_j + d_k``; otherwise it is on the axis of the nearest sensor,
    ``c = o_k + (d_k + r) u_k``. ``lost`` = no sensor in ``use`` sees anything (both errors 0.0).
    ``aperture_rad`` must be the scan's cone angle. ``range_m`` is unused by the geometry
    (readings beyond it are already ``inf``) and kept for the pinned signature.
    """
    del range_m
    kernels = _kernels(tuple(float(b) for b in bearings), float(body_radius), float(aperture_rad),
                       tuple(int(k) for k in use), float(optimal_distance))
    estimates = kernels.estimate(np.ascontiguousarray(distances, dtype=np.float64))
    return estimates[:, 0], estimates[:, 1], estimates[:, 2] != 0.0


@lru_cache(maxsize=32)
def _kernels(bearings: tuple[float, ...], body_radius: float, aperture_rad: float, use: tuple[int, ...],
             optimal_distance: float) -> SensingKernels:
    return SensingKernels(body_radius=body_radius, bearings=bearings, range_m=RANGE_M,
                          aperture_rad=aperture_rad, optimal_distance=optimal_distance, use=use)
