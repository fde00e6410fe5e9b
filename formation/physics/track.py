"""Closed lines drawn on the floor, parameterised by arc length s in [0, length).

A `Track` is travelled in the direction of increasing s. `project` returns the signed lateral offset of
points from the line: positive = left of the direction of travel. `TRACKS` maps scenario names to
constructors (CONVENTIONS §7).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from formation.jit import kernel
from formation.physics.kinematics import wrap_angle


class Track(ABC):
    """A closed line on the floor, travelled in the direction of increasing arc length."""

    @property
    @abstractmethod
    def length(self) -> float:
        """Total arc length in m."""

    @abstractmethod
    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        """Points at arc lengths s (wrapped modulo `length`): shape s.shape + (2,)."""

    @abstractmethod
    def tangent_at(self, s: np.ndarray | float) -> np.ndarray | float:
        """Heading of the direction of travel at arc lengths s, in (-pi, pi]."""

    @abstractmethod
    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest line point of each of points (N, 2): (s (N,), signed lateral offset (N,), + = left)."""

    def lateral_offset(self, points: np.ndarray) -> np.ndarray:
        """The signed lateral offset (N,) of `project` alone (the floor sensors need only this)."""
        return self.project(points)[1]

    def arc_delta(self, s_from: np.ndarray | float, s_to: np.ndarray | float) -> np.ndarray | float:
        """Signed arc length from s_from to s_to the short way round, in [-length/2, length/2)."""
        half = self.length / 2.0
        return (np.subtract(s_to, s_from) + half) % self.length - half

    def polyline(self, n: int = 256) -> np.ndarray:
        """n points (n, 2) evenly spaced in arc length, for drawing (not closed: add the first point)."""
        return self.point_at(np.arange(n) * (self.length / n))


@dataclass(frozen=True)
class Circle(Track):
    """A circle travelled counter-clockwise, s = 0 at the point (centre_x + radius, centre_y)."""

    radius: float = 0.5
    """Radius in m."""
    centre: tuple[float, float] = (0.0, 0.0)
    """Centre (x, y) in m."""

    def __post_init__(self) -> None:
        if not self.radius > 0:
            raise ValueError(f"radius must be > 0, got {self.radius}")

    @property
    def length(self) -> float:
        return 2.0 * math.pi * self.radius

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        phi = np.asarray(s, dtype=np.float64) / self.radius
        return np.stack(
            [self.centre[0] + self.radius * np.cos(phi), self.centre[1] + self.radius * np.sin(phi)], axis=-1
        )

    def tangent_at(self, s: np.ndarray | float) -> np.ndarray | float:
        return wrap_angle(np.asarray(s, dtype=np.float64) / self.radius + np.pi / 2.0)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        points = np.asarray(points, dtype=np.float64)
        dx = points[..., 0] - self.centre[0]
        dy = points[..., 1] - self.centre[1]
        s = np.mod(np.arctan2(dy, dx), 2.0 * np.pi) * self.radius
        return s, self.radius - np.hypot(dx, dy)

    def lateral_offset(self, points: np.ndarray) -> np.ndarray:
        return self.radius - np.hypot(points[..., 0] - self.centre[0], points[..., 1] - self.centre[1])


@kernel
def circle_offsets_into(points, radius, centre_x, centre_y, out):
    """`Circle.lateral_offset` of (M, 2) points into `out` (M,), as a compiled loop. `np.hypot`
    (libm's hypot, compiled or not, as the numpy method), not `math.hypot`: CPython's own differs
    in the last bit."""
    for i in range(points.shape[0]):
        out[i] = radius - np.hypot(points[i, 0] - centre_x, points[i, 1] - centre_y)


_ELLIPSE_TABLE_SIZE = 4096
_ELLIPSE_COARSE = 32
_ELLIPSE_NEWTON_STEPS = 4


@dataclass(frozen=True)
class Ellipse(Track):
    """An axis-aligned ellipse travelled counter-clockwise, s = 0 at (centre_x + semi_x, centre_y).

    Points are E(t) = centre + (semi_x cos t, semi_y sin t). Arc length s(t) comes from a table of the
    trapezoid integral of |E'(t)| on 4096 samples (spectrally accurate for the total length); `project`
    finds the nearest t by a coarse search over 32 samples refined with 4 Newton steps on
    d/dt |P - E(t)|^2 = 0.
    """

    semi_x: float = 0.6
    """Semi-axis along x in m."""
    semi_y: float = 0.4
    """Semi-axis along y in m."""
    centre: tuple[float, float] = (0.0, 0.0)
    """Centre (x, y) in m."""
    _t_table: np.ndarray = field(init=False, repr=False, compare=False)
    _s_table: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (self.semi_x > 0 and self.semi_y > 0):
            raise ValueError(f"semi-axes must be > 0, got {self.semi_x}, {self.semi_y}")
        t = np.linspace(0.0, 2.0 * np.pi, _ELLIPSE_TABLE_SIZE + 1)
        speed = self._speed(t)
        s = np.concatenate([[0.0], np.cumsum((speed[1:] + speed[:-1]) / 2.0 * np.diff(t))])
        object.__setattr__(self, "_t_table", t)
        object.__setattr__(self, "_s_table", s)

    def _speed(self, t: np.ndarray) -> np.ndarray:
        return np.hypot(self.semi_x * np.sin(t), self.semi_y * np.cos(t))

    @property
    def length(self) -> float:
        return float(self._s_table[-1])

    def _t_of_s(self, s: np.ndarray | float) -> np.ndarray:
        return np.interp(np.mod(np.asarray(s, dtype=np.float64), self.length), self._s_table, self._t_table)

    def _s_of_t(self, t: np.ndarray) -> np.ndarray:
        return np.interp(np.mod(t, 2.0 * np.pi), self._t_table, self._s_table)

    def _point(self, t: np.ndarray) -> np.ndarray:
        return np.stack(
            [self.centre[0] + self.semi_x * np.cos(t), self.centre[1] + self.semi_y * np.sin(t)], axis=-1
        )

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        return self._point(self._t_of_s(s))

    def tangent_at(self, s: np.ndarray | float) -> np.ndarray | float:
        t = self._t_of_s(s)
        heading = np.arctan2(self.semi_y * np.cos(t), -self.semi_x * np.sin(t))
        return float(heading) if heading.ndim == 0 else heading

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        points = np.asarray(points, dtype=np.float64)
        px = points[..., 0] - self.centre[0]
        py = points[..., 1] - self.centre[1]
        a, b = self.semi_x, self.semi_y
        coarse = np.linspace(0.0, 2.0 * np.pi, _ELLIPSE_COARSE, endpoint=False)
        d2 = (px[..., None] - a * np.cos(coarse)) ** 2 + (py[..., None] - b * np.sin(coarse)) ** 2
        t = coarse[np.argmin(d2, axis=-1)]
        max_step = np.pi / _ELLIPSE_COARSE
        for _ in range(_ELLIPSE_NEWTON_STEPS):
            cos_t, sin_t = np.cos(t), np.sin(t)
            # g1, g2: first and second derivative of g(t) = |P - E(t)|^2 / 2; Newton where g is convex
            g1 = px * a * sin_t - py * b * cos_t - (a * a - b * b) * sin_t * cos_t
            g2 = px * a * cos_t + py * b * sin_t - (a * a - b * b) * (cos_t * cos_t - sin_t * sin_t)
            convex = g2 > 0
            step = np.where(convex, g1 / np.where(convex, g2, 1.0), 0.0)
            t = t - np.clip(step, -max_step, max_step)
        ex, ey = a * np.cos(t), b * np.sin(t)
        # left normal of the CCW tangent (-a sin t, b cos t) is (-b cos t, -a sin t)
        nx, ny = -b * np.cos(t), -a * np.sin(t)
        lateral = ((px - ex) * nx + (py - ey) * ny) / np.hypot(nx, ny)
        return self._s_of_t(t), lateral


@dataclass(frozen=True)
class RoundedRectangle(Track):
    """An axis-aligned rectangle with rounded corners, travelled counter-clockwise.

    s = 0 at the middle of the right side (centre_x + half_x, centre_y). The line is the set of points at
    distance ``corner_radius`` from the inner rectangle [-a, a] x [-b, b] (a = half_x - r, b = half_y - r),
    which makes `project` analytic: clamp the point to the inner rectangle, then step out by r.
    """

    half_x: float = 0.6
    """Half the outer width along x, in m."""
    half_y: float = 0.4
    """Half the outer height along y, in m."""
    corner_radius: float = 0.2
    """Radius of the 4 corner arcs, in m (0 < r < min(half_x, half_y))."""
    centre: tuple[float, float] = (0.0, 0.0)
    """Centre (x, y) in m."""
    _pieces: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not 0 < self.corner_radius < min(self.half_x, self.half_y):
            raise ValueError("need 0 < corner_radius < min(half_x, half_y)")
        a, b, r = self.half_x - self.corner_radius, self.half_y - self.corner_radius, self.corner_radius
        quarter = r * np.pi / 2
        # rows: start s, is_arc, x, y (line start or arc centre), angle (line heading or arc start angle)
        rows, start = [], 0.0
        for length, is_arc, x, y, angle in (
            (b, 0, a + r, 0.0, np.pi / 2), (quarter, 1, a, b, 0.0), (2 * a, 0, a, b + r, np.pi),
            (quarter, 1, -a, b, np.pi / 2), (2 * b, 0, -a - r, b, -np.pi / 2), (quarter, 1, -a, -b, np.pi),
            (2 * a, 0, -a, -b - r, 0.0), (quarter, 1, a, -b, 3 * np.pi / 2), (b, 0, a + r, -b, np.pi / 2),
        ):  # fmt: skip
            rows.append((start, is_arc, x, y, angle))
            start += length
        object.__setattr__(self, "_pieces", np.array(rows))

    @property
    def length(self) -> float:
        a, b = self.half_x - self.corner_radius, self.half_y - self.corner_radius
        return 4.0 * (a + b) + 2.0 * np.pi * self.corner_radius

    def _piece_at(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        s = np.mod(np.asarray(s, dtype=np.float64), self.length)
        index = np.clip(np.searchsorted(self._pieces[:, 0], s, side="right") - 1, 0, len(self._pieces) - 1)
        return self._pieces[index], s - self._pieces[index, 0]

    def point_at(self, s: np.ndarray | float) -> np.ndarray:
        piece, along = self._piece_at(s)
        r = self.corner_radius
        is_arc = piece[..., 1] > 0
        angle = np.where(is_arc, piece[..., 4] + along / r, piece[..., 4])
        x = np.where(is_arc, piece[..., 2] + r * np.cos(angle), piece[..., 2] + along * np.cos(angle))
        y = np.where(is_arc, piece[..., 3] + r * np.sin(angle), piece[..., 3] + along * np.sin(angle))
        return np.stack([x + self.centre[0], y + self.centre[1]], axis=-1)

    def tangent_at(self, s: np.ndarray | float) -> np.ndarray | float:
        piece, along = self._piece_at(s)
        is_arc = piece[..., 1] > 0
        return wrap_angle(np.where(is_arc, piece[..., 4] + along / self.corner_radius + np.pi / 2, piece[..., 4]))

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        points = np.asarray(points, dtype=np.float64)
        r = self.corner_radius
        a, b = self.half_x - r, self.half_y - r
        px = points[..., 0] - self.centre[0]
        py = points[..., 1] - self.centre[1]
        qx, qy = np.clip(px, -a, a), np.clip(py, -b, b)  # nearest point of the inner rectangle
        gap = np.hypot(px - qx, py - qy)
        outside = gap > 0
        # inside the inner rectangle: leave through the nearest side
        to_side = np.minimum(a - np.abs(px), b - np.abs(py))
        through_x = (a - np.abs(px)) <= (b - np.abs(py))
        qx = np.where(outside | ~through_x, qx, np.copysign(a, px))
        qy = np.where(outside | through_x, qy, np.copysign(b, py))
        safe_gap = np.where(outside, gap, 1.0)
        nx = np.where(outside, (px - qx) / safe_gap, np.where(through_x, np.copysign(1.0, px), 0.0))
        ny = np.where(outside, (py - qy) / safe_gap, np.where(through_x, 0.0, np.copysign(1.0, py)))
        lateral = np.where(outside, r - gap, r + to_side)
        s = self._arc_length(qx, qy, nx, ny, a, b, r)
        return s, lateral

    def _arc_length(self, qx, qy, nx, ny, a, b, r) -> np.ndarray:
        """Arc length of the line point q + r n (q on the inner rectangle, n its outward unit normal)."""
        quarter = r * np.pi / 2
        up = np.arctan2(np.abs(ny), np.abs(nx))  # angle of n from the x axis toward the y axis, in [0, pi/2]
        top, bottom, right, left = qy == b, qy == -b, qx == a, qx == -a
        choices = [
            (right & top, b + r * up),
            (left & top, b + quarter + 2 * a + r * (np.pi / 2 - up)),
            (left & bottom, 3 * b + 2 * quarter + 2 * a + r * up),
            (right & bottom, 3 * b + 3 * quarter + 4 * a + r * (np.pi / 2 - up)),
            (right, qy),
            (top, b + quarter + (a - qx)),
            (left, 2 * quarter + 2 * a + 2 * b - qy),
            (bottom, 3 * b + 3 * quarter + 2 * a + (qx + a)),
        ]
        s = np.select([c for c, _ in choices], [v for _, v in choices], default=0.0)
        return np.mod(s, self.length)


TRACKS: dict[str, type[Track]] = {"circle": Circle, "ellipse": Ellipse, "rounded_rectangle": RoundedRectangle}
"""Scenario name -> track class; call it with the track's keyword arguments."""
