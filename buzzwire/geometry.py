"""Loop geometry, hit test, progress and goal indices (thesis eqs. 4.3-4.5). Pure numpy.

The loop is seen from above as a thin rectangle: ``length`` (t_loop) along its longitudinal
axis u, ``diameter`` (d_loop) along its lateral axis w (w points to the loop's left). The wire
runs through it along u. Its inner corners, in the loop frame (u, w):

    A = (-t/2, +d/2)  back-left        B = (+t/2, +d/2)  front-left
    C = (-t/2, -d/2)  back-right       D = (+t/2, -d/2)  front-right

so BD is the front edge and AC the back edge, each measured from its left end (A or B) as
in thesis Fig. 4.4a. (Eq. 4.3 as printed adds d/2 to x and t/2 to y, i.e. a loop lying along
its direction of motion, which contradicts Fig. 4.4 and the starting heading; we follow Fig. 4.4.)
"""

from __future__ import annotations

import math

import numpy as np

CORNER_NAMES = ("A", "B", "C", "D")
"""Order of the rows returned by :func:`loop_corners_local` and :func:`loop_corners`."""


def loop_corners_local(diameter: float, length: float) -> np.ndarray:
    """(4, 2) inner corners A, B, C, D in the loop frame (u, w)."""
    half_t, half_d = length / 2.0, diameter / 2.0
    return np.array([(-half_t, half_d), (half_t, half_d), (-half_t, -half_d), (half_t, -half_d)])


def loop_corners(pose: tuple[float, float, float], diameter: float, length: float) -> np.ndarray:
    """(4, 2) global coordinates of the inner corners A, B, C, D of a loop at ``pose``."""
    x, y, theta = pose
    local = loop_corners_local(diameter, length)
    cos_t, sin_t = math.cos(theta), math.sin(theta)
    rotation = np.array([[cos_t, -sin_t], [sin_t, cos_t]])
    return local @ rotation.T + (x, y)


def to_loop_frame(
    xs: np.ndarray, ys: np.ndarray, pose: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Coordinates (u, w) of global points (xs, ys) in the frame of a loop at ``pose``."""
    x, y, theta = pose
    cos_t, sin_t = math.cos(theta), math.sin(theta)
    dx, dy = xs - x, ys - y
    return cos_t * dx + sin_t * dy, cos_t * dy - sin_t * dx


def corner_distance_sq(u: np.ndarray, w: np.ndarray, diameter: float, length: float) -> np.ndarray:
    """Squared distance from points (u, w) in the loop frame to the nearest of A, B, C, D.

    The corners are (+-t/2, +-d/2), so the nearest one to (u, w) is (sign(u) t/2, sign(w) d/2).
    """
    du = np.abs(u) - length / 2.0
    dw = np.abs(w) - diameter / 2.0
    return du * du + dw * dw


def hits(
    pose: tuple[float, float, float],
    points: np.ndarray,
    *,
    diameter: float,
    length: float,
    thickness: float,
) -> bool:
    """True if any of ``points`` (n, 2) lies within ``thickness`` (r_wire) of a corner A-D.

    Brute force over all corners and points (eq. 4.3 and the rule d_wire <= r_wire).
    """
    corners = loop_corners(pose, diameter, length)
    diff = points[None, :, :] - corners[:, None, :]
    return bool(np.min(np.einsum("cpk,cpk->cp", diff, diff)) <= thickness * thickness)


def progress_index(position: tuple[float, float], wire: np.ndarray) -> int:
    """Index i_k of the wire point nearest ``position`` (eq. 4.4); ties go to the lowest index."""
    diff = wire - np.asarray(position, dtype=float)
    return int(np.argmin(np.einsum("pk,pk->p", diff, diff)))


def goal_index(wire: np.ndarray, goal: float) -> int:
    """i_goal (eq. 4.5): first index whose point is at least ``goal`` from the start ``wire[0]``.

    If no point is that far (a short user wire), the last index: the finish is the wire's end.
    A relative tolerance of 1e-9 absorbs rounding of points that lie exactly at ``goal``.
    """
    distance = np.linalg.norm(wire - wire[0], axis=1)
    far = np.nonzero(distance >= goal * (1.0 - 1e-9))[0]
    return int(far[0]) if far.size else len(wire) - 1
