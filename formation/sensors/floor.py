"""The e-puck's 3 ground (floor) sensors reading a dark line drawn along a `Track` (pure numpy).

Geometry (our assumption; the GCtronic ground-sensor module puts its 3 down-looking IR sensors side by
side under the front edge of the body, about 1 cm apart): in the robot frame (x forward, y left) the
sensors sit at ``x = FLOOR_SENSOR_FORWARD_M`` = 0.03 m and ``y = +0.01, 0, -0.01`` m, ordered
(left, centre, right); both constants live with the other e-puck constants in `formation.physics.epuck`.

Reading model: each sensor sees a small spot of the floor whose intensity profile is a logistic
distribution of scale ``spot_scale`` (default 0.002 m, i.e. a standard deviation of 3.6 mm). The
reading is the fraction of the spot covered by the dark line of width ``line_width`` (default 0.02 m),
which for a lateral distance d between the sensor and the line's centre is exactly

    reading(d) = L((w/2 - d) / s) - L((-w/2 - d) / s),   L(x) = 1 / (1 + exp(-x))
               = (tanh((w/2 - d) / 2s) + tanh((w/2 + d) / 2s)) / 2.

1 = on the line (dark), 0 = bare floor: the inverse of the raw e-puck value (high on white). The
profile is smooth and symmetric in d, so a controller gets a continuous signal.
"""

from __future__ import annotations

import math

import numpy as np

from formation.jit import kernel
from formation.physics.epuck import FLOOR_SENSOR_FORWARD_M, FLOOR_SENSOR_LATERAL_M
from formation.physics.track import Track

DEFAULT_LINE_WIDTH_M = 0.02
"""Default width of the dark line, in m."""
DEFAULT_SPOT_SCALE_M = 0.002
"""Default logistic scale of a sensor's floor spot, in m."""
_DEFAULT_OFFSETS = FLOOR_SENSOR_FORWARD_M + 1j * np.array(FLOOR_SENSOR_LATERAL_M)


def floor_sensor_points(
    poses: np.ndarray,
    forward: float = FLOOR_SENSOR_FORWARD_M,
    lateral: tuple[float, float, float] = FLOOR_SENSOR_LATERAL_M,
) -> np.ndarray:
    """World positions (N, 3, 2) of the 3 floor sensors of robots at poses (N, 3)."""
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    if forward == FLOOR_SENSOR_FORWARD_M and lateral == FLOOR_SENSOR_LATERAL_M:
        offsets = _DEFAULT_OFFSETS
    else:
        offsets = forward + 1j * np.asarray(lateral, dtype=np.float64)
    # complex arithmetic: world point = (x + i y) + e^(i heading) * (forward + i lateral)
    points = poses[:, 0:2].view(np.complex128) + np.exp(1j * poses[:, 2:3]) * offsets
    return points.view(np.float64).reshape(poses.shape[0], offsets.shape[0], 2)


def line_profile(
    distance: np.ndarray, line_width: float = DEFAULT_LINE_WIDTH_M, spot_scale: float = DEFAULT_SPOT_SCALE_M
) -> np.ndarray:
    """Fraction in [0, 1] of a sensor spot covered by a line at lateral distance ``distance`` (any sign)."""
    half = line_width / 2.0
    scaled = np.multiply(distance, 1.0 / (2.0 * spot_scale))
    edge = half / (2.0 * spot_scale)
    return 0.5 * (np.tanh(edge - scaled) + np.tanh(edge + scaled))


def floor_readings(
    track: Track,
    poses: np.ndarray,
    line_width: float = DEFAULT_LINE_WIDTH_M,
    spot_scale: float = DEFAULT_SPOT_SCALE_M,
    forward: float = FLOOR_SENSOR_FORWARD_M,
    lateral: tuple[float, float, float] = FLOOR_SENSOR_LATERAL_M,
) -> np.ndarray:
    """Readings (N, 3) in [0, 1] (left, centre, right; 1 = on the line) of robots at poses (N, 3).

    The same as `line_profile(track.lateral_offset(floor_sensor_points(...)))`, with the two
    pure parts as compiled loops (`_points_into`, `_profile_into`): the env calls this every step
    for one robot, where numpy's per-call cost dominates (tests/sensors checks both forms agree).
    """
    poses = np.ascontiguousarray(poses, dtype=np.float64)
    points = np.empty((poses.shape[0] * len(lateral), 2))
    _points_into(poses, forward, np.asarray(lateral, dtype=np.float64), points)
    readings = np.empty(points.shape[0])
    _profile_into(track.lateral_offset(points), line_width, spot_scale, readings)
    return readings.reshape(poses.shape[0], len(lateral))


@kernel
def _points_into(poses, forward, lateral, out):
    """`floor_sensor_points` into `out` (N * 3, 2): (x, y) + e^(i heading) (forward + i lateral)."""
    n = lateral.shape[0]
    for r in range(poses.shape[0]):
        c, s = math.cos(poses[r, 2]), math.sin(poses[r, 2])
        for k in range(n):
            out[r * n + k, 0] = poses[r, 0] + (c * forward - s * lateral[k])
            out[r * n + k, 1] = poses[r, 1] + (c * lateral[k] + s * forward)


@kernel
def _profile_into(distance, line_width, spot_scale, out):
    """`line_profile` of each distance into `out`."""
    half = line_width / 2.0
    inverse = 1.0 / (2.0 * spot_scale)
    edge = half / (2.0 * spot_scale)
    for i in range(distance.shape[0]):
        scaled = distance[i] * inverse
        out[i] = 0.5 * (math.tanh(edge - scaled) + math.tanh(edge + scaled))
