"""The env's sensing step as compiled loops (`formation.jit`): IR scan, estimator v2, ground truth.

Same models as their references, written as scalar loops so that numba can compile them:

* `scan_into` is `formation.sensors.proximity.scan` for thin walls (cone vs discs and segments,
  docs/sensors.md), one (robot, sensor) at a time with the complex products written out in
  numpy's order. It evaluates every wall (no culling needed: a loop over 4 walls is cheap).
  One difference at a measure-zero edge: a cone edge exactly parallel to a wall is handled by
  its half-plane test (vacuous or empty), where the numpy form divides by a signed zero.
* `estimate_into` is `embedded.estimator.Estimator` line for line (pairs by increasing
  d_j + d_k, the four type combinations, the outer intersection first, the axis fallback).
* `absolute_errors_into` is `formation.sensors.estimator.absolute_errors`.

tests/sensors/test_sensor_kernels.py holds each to its reference (1e-12) on random layouts, and
the compiled form to the interpreted one bit for bit. (Lengths are `sqrt(x*x + y*y)`, correctly
rounded in both forms, not `math.hypot`, whose CPython and numba versions differ in the last bit.) `SensingKernels` packs the constants once for an env.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from embedded.estimator import TOLERANCE, adjacent_pairs
from formation.jit import kernel


@kernel
def scan_into(poses, walls, body_radius, cos_b, sin_b, range_m, cos_half, sin_half, out):
    """Distances (R, K) into `out`: every sensor to the nearest other robot or thin wall point in
    its cone (`inf` = nothing within `range_m`). `cos_b`, `sin_b`: (K,) bearings; `cos_half`,
    `sin_half`: of half the aperture. Walls are (W, 4) segments (x0, y0, x1, y1)."""
    n_robots = poses.shape[0]
    n_sensors = cos_b.shape[0]
    n_walls = walls.shape[0]
    inf = math.inf
    r2 = body_radius * body_radius
    for r in range(n_robots):
        x, y, heading = poses[r, 0], poses[r, 1], poses[r, 2]
        ch, sh = math.cos(heading), math.sin(heading)
        for k in range(n_sensors):
            ux = ch * cos_b[k] - sh * sin_b[k]  # axis = e^{i heading} * e^{i bearing}
            uy = ch * sin_b[k] + sh * cos_b[k]
            ox = x + body_radius * ux  # apex on the body surface
            oy = y + body_radius * uy
            best = inf
            for t in range(n_robots):  # discs: the other robots
                if t == r:
                    continue
                dx, dy = poses[t, 0] - ox, poses[t, 1] - oy
                lx = dx * ux - dy * -uy  # centre in the sensor frame: d * conj(axis)
                ly = dx * -uy + dy * ux
                right_x = lx * cos_half - ly * sin_half  # seen from the right edge ray
                right_y = lx * sin_half + ly * cos_half
                left_x = lx * cos_half - ly * -sin_half  # seen from the left edge ray
                left_y = lx * -sin_half + ly * cos_half
                p = max(left_x, right_x)
                q = max(left_y, -right_y)
                if q <= 0.0:  # centre direction inside the cone: nearest point on the centre line
                    p = math.sqrt(lx * lx + ly * ly)
                    q = 0.0
                chord2 = r2 - q * q
                if chord2 < 0.0:
                    continue  # the edge ray misses the disc
                half_chord = math.sqrt(chord2)
                if p + half_chord >= 0.0 and p - half_chord < best:
                    best = p - half_chord
            # inward normals of the two edge lines, conjugated: (s + ic) conj(u) and (s - ic) conj(u)
            n0x = sin_half * ux - cos_half * -uy
            n0y = sin_half * -uy + cos_half * ux
            n1x = sin_half * ux - -cos_half * -uy
            n1y = sin_half * -uy + -cos_half * ux
            for w in range(n_walls):
                ax, ay = walls[w, 0], walls[w, 1]
                ex, ey = walls[w, 2] - ax, walls[w, 3] - ay
                rel_x, rel_y = ax - ox, ay - oy
                lo, hi = 0.0, 1.0
                for nx, ny in ((n0x, n0y), (n1x, n1y)):
                    offset = nx * rel_x - ny * rel_y  # n . (A - o)
                    slope = nx * -ex - ny * -ey  # -n . (B - A)
                    if slope == 0.0:  # edge line parallel to the wall: all of it or none
                        if offset < 0.0:
                            lo = inf
                    elif slope < 0.0:
                        lo = max(lo, offset / slope)
                    else:
                        hi = min(hi, offset / slope)
                if lo > hi:
                    continue
                norm2 = ex * ex - ey * -ey
                foot_x, foot_y = -ex / norm2, ey / norm2  # -conj(e) / |e|^2
                foot = rel_x * foot_x - rel_y * foot_y
                t = min(max(foot, lo), hi)  # convex in t: clamp the unconstrained foot
                near_x, near_y = rel_x + t * ex, rel_y + t * ey
                d = math.sqrt(near_x * near_x + near_y * near_y)
                if d < best:
                    best = d
            if best < 0.0:
                best = 0.0
            out[r, k] = inf if best > range_m else best


@kernel
def _intersections(ax, ay, ra, bx, by, rb, points):
    """Circle intersections into `points` (2, 2), the one left of A -> B first; returns their count
    (0 or 2), as `embedded.estimator.circle_intersections`."""
    ex, ey = bx - ax, by - ay
    length = math.sqrt(ex * ex + ey * ey)
    if length == 0.0:
        return 0
    ex, ey = ex / length, ey / length
    a = (ra * ra - rb * rb + length * length) / (2.0 * length)
    h2 = ra * ra - a * a
    if h2 < -TOLERANCE * ra:
        return 0
    h = math.sqrt(h2) if h2 > 0.0 else 0.0
    px, py = ax + a * ex, ay + a * ey
    points[0, 0], points[0, 1] = px - h * ey, py + h * ex
    points[1, 0], points[1, 1] = px + h * ey, py - h * ex
    return 2


@kernel
def _circle(sensors, s, d, edge, side, body_radius):
    """Constraint circle (x, y, radius) of sensor s for reading d (`edge`: edge type)."""
    if not edge:
        return sensors[s, 0], sensors[s, 1], d + body_radius
    col = 4 if side > 0 else 6
    return sensors[s, 0] + d * sensors[s, col], sensors[s, 1] + d * sensors[s, col + 1], body_radius


@kernel
def _accepts(sensors, s, d, edge, side, cx, cy, cos_half):
    """Does centre (cx, cy) satisfy sensor s's type condition for reading d?"""
    ox, oy, ux, uy = sensors[s, 0], sensors[s, 1], sensors[s, 2], sensors[s, 3]
    dx, dy = cx - ox, cy - oy
    along = dx * ux + dy * uy
    norm = math.sqrt(dx * dx + dy * dy)
    if not edge:
        return along >= cos_half * norm - TOLERANCE
    across = (ux * dy - uy * dx) * side
    if across <= 0.0 or along > cos_half * norm + TOLERANCE:
        return False
    col = 4 if side > 0 else 6
    vx, vy = sensors[s, col], sensors[s, col + 1]
    return (cx - ox - d * vx) * vx + (cy - oy - d * vy) * vy >= -TOLERANCE


@kernel
def estimate_into(distances, sensors, use, pairs, body_radius, cos_half, optimal_distance, out):
    """Estimator v2 of each row of `distances` (F, 8) into `out` (F, 3): distance error, angular
    error, lost (1.0 / 0.0). `sensors` (8, 8): per sensor ox, oy, ux, uy, v+ (x, y), v- (x, y);
    `use`: the used sensors; `pairs` (P, 2): adjacent used pairs in bearing order."""
    inf = math.inf
    n_pairs = pairs.shape[0]
    sums = np.empty(n_pairs)
    order = np.empty(n_pairs, np.int64)
    points = np.empty((2, 2))
    for f in range(distances.shape[0]):
        row = distances[f]
        nearest, best = inf, -1
        for s in use:
            if row[s] < nearest:
                nearest, best = row[s], s
        if best < 0:
            out[f, 0], out[f, 1], out[f, 2] = 0.0, 0.0, 1.0
            continue
        n_seen = 0
        for p in range(n_pairs):  # seen pairs, stable insertion sort by d_j + d_k
            dj, dk = row[pairs[p, 0]], row[pairs[p, 1]]
            if dj == inf or dk == inf:
                continue
            total = dj + dk
            i = n_seen
            while i > 0 and sums[i - 1] > total:
                sums[i], order[i] = sums[i - 1], order[i - 1]
                i -= 1
            sums[i], order[i] = total, p
            n_seen += 1
        found = False
        cx, cy = 0.0, 0.0
        for i in range(n_seen):
            j, k = pairs[order[i], 0], pairs[order[i], 1]
            dj, dk = row[j], row[k]
            for combo in range(4):  # (centre, centre), (centre, edge), (edge, centre), (edge, edge)
                edge_j, edge_k = combo >= 2, combo % 2 == 1
                ax, ay, ra = _circle(sensors, j, dj, edge_j, 1, body_radius)
                bx, by, rb = _circle(sensors, k, dk, edge_k, -1, body_radius)
                for c in range(_intersections(ax, ay, ra, bx, by, rb, points)):
                    px, py = points[c, 0], points[c, 1]
                    if (_accepts(sensors, j, dj, edge_j, 1, px, py, cos_half)
                            and _accepts(sensors, k, dk, edge_k, -1, px, py, cos_half)):
                        cx, cy, found = px, py, True
                        break
                if found:
                    break
            if found:
                break
        if not found:  # on the axis of the nearest sensor
            reach = nearest + body_radius
            cx = sensors[best, 0] + reach * sensors[best, 2]
            cy = sensors[best, 1] + reach * sensors[best, 3]
        out[f, 0] = math.sqrt(cx * cx + cy * cy) - optimal_distance
        out[f, 1] = math.atan2(cy, cx)
        out[f, 2] = 0.0


@kernel
def absolute_errors_into(poses, optimal_distance, out):
    """Ground-truth distance and angular errors (F, 2) into `out` of followers 1..R-1 (robot i
    follows robot i - 1), the bearing wrapped to (-pi, pi] as `wrap_angle`."""
    two_pi = 2.0 * math.pi
    for f in range(poses.shape[0] - 1):
        dx = poses[f, 0] - poses[f + 1, 0]
        dy = poses[f, 1] - poses[f + 1, 1]
        out[f, 0] = math.sqrt(dx * dx + dy * dy) - optimal_distance
        bearing = math.atan2(dy, dx) - poses[f + 1, 2]
        out[f, 1] = math.pi - (math.pi - bearing) % two_pi


class SensingKernels:
    """The constants of one sensor geometry, packed once for the kernels."""

    def __init__(
        self,
        *,
        body_radius: float,
        bearings: Sequence[float],
        range_m: float,
        aperture_rad: float,
        optimal_distance: float,
        use: Sequence[int],
    ) -> None:
        if not 0.0 < aperture_rad < math.pi:
            raise ValueError(f"aperture_rad must be in (0, pi), got {aperture_rad}")
        half = 0.5 * aperture_rad
        self.body_radius = float(body_radius)
        self.range_m = float(range_m)
        self.optimal_distance = float(optimal_distance)
        self.cos_b = np.cos(np.asarray(bearings, dtype=np.float64))
        self.sin_b = np.sin(np.asarray(bearings, dtype=np.float64))
        self.cos_half, self.sin_half = math.cos(half), math.sin(half)
        self.sensors = np.array([
            [body_radius * math.cos(b), body_radius * math.sin(b), math.cos(b), math.sin(b),
             math.cos(b + half), math.sin(b + half), math.cos(b - half), math.sin(b - half)]
            for b in bearings
        ])
        self.use = np.array(use, dtype=np.int64)
        self.pairs = np.array(adjacent_pairs(list(bearings), list(use)), dtype=np.int64).reshape(-1, 2)

    def scan(self, poses: np.ndarray, walls: np.ndarray) -> np.ndarray:
        """A new (R, K) array of sensor distances (`scan_into`)."""
        out = np.empty((poses.shape[0], self.cos_b.shape[0]))
        scan_into(poses, walls, self.body_radius, self.cos_b, self.sin_b, self.range_m,
                  self.cos_half, self.sin_half, out)
        return out

    def estimate(self, distances: np.ndarray) -> np.ndarray:
        """A new (F, 3) array: estimated distance error, angular error, lost (`estimate_into`)."""
        out = np.empty((distances.shape[0], 3))
        estimate_into(distances, self.sensors, self.use, self.pairs, self.body_radius,
                      self.cos_half, self.optimal_distance, out)
        return out

    def absolute_errors(self, poses: np.ndarray) -> np.ndarray:
        """A new (R - 1, 2) array of ground-truth errors (`absolute_errors_into`)."""
        out = np.empty((poses.shape[0] - 1, 2))
        absolute_errors_into(poses, self.optimal_distance, out)
        return out
