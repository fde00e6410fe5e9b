"""8 sensor distances -> (distance_error, angular_error, lost): estimator v2 (geometric inversion).

The simulator's `formation.sensors.estimator.estimate_from_readings` implements the same algorithm
with numpy; a parity test holds both to 1e-12. Geometry in the follower's frame (origin = body
centre, +x = heading): sensor s sits at `o_s = r u_s` on the body circle, `u_s` = unit vector at
its bearing, and sees a cone of half-angle `h = aperture / 2` around `u_s`. Its reading `d_s` is
the distance from `o_s` to the nearest point of the target disc (radius `r`) inside the cone, so
(the scan model of docs/sensors.md) either
* **centre type**: the target centre `c` lies inside the cone and `|c - o_s| = d_s + r`, or
* **edge type**: `c` lies outside the cone and the cone's edge ray `o_s + t v_s` enters the disc
  at `t = d_s`, i.e. `|c - (o_s + d_s v_s)| = r` (the edge facing the target).

Algorithm (docs/sensors.md):
1. only sensors in `use` count (default ps0, ps1, ps2, ps5, ps6, ps7); `lost` = none of them
   sees anything (all `inf`): then both errors are 0.0;
2. for every pair of sensors adjacent in bearing order that both see something, in the order
   of increasing `d_j + d_k`, try the type combinations (centre, centre), (centre, edge),
   (edge, centre), (edge, edge): each gives two circles, whose intersections are the candidate centres; a
   candidate is accepted if it satisfies its type conditions (inside / outside the cone on the
   edge's side, the edge ray entering the disc at `d_s`), tolerance `TOLERANCE`; the first
   accepted candidate (combinations and intersection points in the order above, the point on the
   outer side first) is the centre;
3. otherwise (one sensor only, or no consistent pair) the centre is on the axis of the nearest
   sensor k: `c = o_k + (d_k + r) u_k` (first of equal readings in `use` order);
4. distance = |c|, bearing = atan2(c_y, c_x); `distance_error = distance - optimal_distance`,
   `angular_error = bearing`.
With exact readings the centre is recovered exactly whenever two adjacent cones see the target.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

DEFAULT_BEARINGS_DEG = (-17.0, -49.0, -90.0, -153.0, 153.0, 90.0, 49.0, 17.0)
"""Bearings of ps0..ps7, degrees CCW from forward (SPEC section 3)."""
DEFAULT_BEARINGS_RAD = tuple(math.radians(b) for b in DEFAULT_BEARINGS_DEG)
"""Bearings of ps0..ps7 in radians."""
DEFAULT_USE = (0, 1, 2, 5, 6, 7)
"""Sensors that look at the robot in front by default."""
BODY_RADIUS_M = 0.037
"""Pinned e-puck body radius (docs/architecture.md)."""
DEFAULT_APERTURE_RAD = math.radians(70.0)
"""Default full cone angle of the simulator's sensor model (formation.sensors.proximity)."""
TOLERANCE = 1e-9
"""Slack in m for the geometric acceptance tests of a candidate centre."""

CENTRE, EDGE = 0, 1
COMBOS = ((CENTRE, CENTRE), (CENTRE, EDGE), (EDGE, CENTRE), (EDGE, EDGE))
"""Type combinations tried for a pair (j, k), in order."""


def adjacent_pairs(bearings: Sequence[float], use: Sequence[int]) -> List[Tuple[int, int]]:
    """Pairs (j, k) of used sensors adjacent in bearing order, b_j < b_k (no wrap-around)."""
    order = sorted(use, key=lambda s: bearings[s])
    return [(order[i], order[i + 1]) for i in range(len(order) - 1)]


def circle_intersections(
    ax: float, ay: float, ra: float, bx: float, by: float, rb: float
) -> List[Tuple[float, float]]:
    """Intersections of circles (A, ra) and (B, rb): [A + a e + h n, A + a e - h n], n = e rotated +90."""
    ex, ey = bx - ax, by - ay
    length = math.sqrt(ex * ex + ey * ey)
    if length == 0.0:
        return []
    ex, ey = ex / length, ey / length
    a = (ra * ra - rb * rb + length * length) / (2.0 * length)
    h2 = ra * ra - a * a
    if h2 < -TOLERANCE * ra:
        return []
    h = math.sqrt(h2) if h2 > 0.0 else 0.0
    px, py = ax + a * ex, ay + a * ey
    return [(px - h * ey, py + h * ex), (px + h * ey, py - h * ex)]


class Estimator:
    """Estimator v2 for fixed sensor geometry (constants precomputed once)."""

    __slots__ = ("body_radius", "range_m", "optimal_distance", "use", "aperture_rad", "_cos_half",
                 "_sensors", "_pairs")

    def __init__(
        self,
        *,
        body_radius: float,
        bearings: Sequence[float],
        range_m: float,
        optimal_distance: float,
        use: Sequence[int] = DEFAULT_USE,
        aperture_rad: float = DEFAULT_APERTURE_RAD,
    ):
        if len(bearings) != 8:
            raise ValueError("the e-puck has 8 IR bearings, got %d" % len(bearings))
        if not range_m > 0.0:
            raise ValueError("range_m must be > 0")
        if not 0.0 < aperture_rad < math.pi:
            raise ValueError("aperture_rad must be in (0, pi)")
        self.body_radius = body_radius
        self.range_m = range_m
        self.optimal_distance = optimal_distance
        self.use = tuple(use)
        self.aperture_rad = aperture_rad
        half = 0.5 * aperture_rad
        self._cos_half = math.cos(half)
        # per sensor: (ox, oy, ux, uy, v+ (x, y), v- (x, y)) with v+- the edges at b +- half
        self._sensors = {}
        for s in range(8):
            b = bearings[s]
            ux, uy = math.cos(b), math.sin(b)
            self._sensors[s] = (body_radius * ux, body_radius * uy, ux, uy,
                                math.cos(b + half), math.sin(b + half),
                                math.cos(b - half), math.sin(b - half))
        self._pairs = tuple(adjacent_pairs(bearings, self.use))

    @classmethod
    def from_dict(cls, params: Dict[str, Any]) -> "Estimator":
        """From the weights file's `estimator` section."""
        return cls(
            body_radius=params["body_radius_m"],
            bearings=params["bearings_rad"],
            range_m=params["range_m"],
            optimal_distance=params["optimal_distance_m"],
            use=params["use"],
            aperture_rad=params["aperture_rad"],
        )

    def _circle(self, s: int, d: float, kind: int, side: int) -> Tuple[float, float, float]:
        """Constraint circle of sensor s: (x, y, radius); `side` +1 = edge at b + h, -1 = at b - h."""
        ox, oy, _, _, px, py, mx, my = self._sensors[s]
        if kind == CENTRE:
            return ox, oy, d + self.body_radius
        vx, vy = (px, py) if side > 0 else (mx, my)
        return ox + d * vx, oy + d * vy, self.body_radius

    def _accepts(self, s: int, d: float, kind: int, side: int, cx: float, cy: float) -> bool:
        """Does centre (cx, cy) satisfy sensor s's type condition for reading d?"""
        ox, oy, ux, uy, px, py, mx, my = self._sensors[s]
        dx, dy = cx - ox, cy - oy
        along = dx * ux + dy * uy
        norm = math.sqrt(dx * dx + dy * dy)
        if kind == CENTRE:
            return along >= self._cos_half * norm - TOLERANCE
        across = (ux * dy - uy * dx) * side
        if across <= 0.0 or along > self._cos_half * norm + TOLERANCE:
            return False  # not outside the cone on this edge's side
        vx, vy = (px, py) if side > 0 else (mx, my)
        return (cx - ox - d * vx) * vx + (cy - oy - d * vy) * vy >= -TOLERANCE  # ray entering

    def centre(self, distances: Sequence[float]) -> Optional[Tuple[float, float]]:
        """Estimated centre (x, y) of the robot in front in the follower's frame; None if lost."""
        inf = math.inf
        nearest, best = inf, -1
        for s in self.use:
            if distances[s] < nearest:
                nearest, best = distances[s], s
        if best < 0:
            return None
        seen = [(distances[j] + distances[k], j, k) for j, k in self._pairs
                if distances[j] != inf and distances[k] != inf]
        seen.sort(key=lambda item: item[0])  # stable: bearing order among equal sums
        for _, j, k in seen:
            dj, dk = distances[j], distances[k]
            for kind_j, kind_k in COMBOS:  # j's edge toward k is at b_j + h, k's at b_k - h
                ax, ay, ra = self._circle(j, dj, kind_j, 1)
                bx, by, rb = self._circle(k, dk, kind_k, -1)
                for cx, cy in circle_intersections(ax, ay, ra, bx, by, rb):
                    if self._accepts(j, dj, kind_j, 1, cx, cy) and self._accepts(k, dk, kind_k, -1, cx, cy):
                        return cx, cy
        ox, oy, ux, uy = self._sensors[best][:4]
        reach = nearest + self.body_radius
        return ox + reach * ux, oy + reach * uy

    def __call__(self, distances: Sequence[float]) -> Tuple[float, float, bool]:
        """(distance_error, angular_error, lost) of 8 sensor distances (m, `inf` = nothing)."""
        c = self.centre(distances)
        if c is None:
            return 0.0, 0.0, True
        return math.hypot(c[0], c[1]) - self.optimal_distance, math.atan2(c[1], c[0]), False


def estimate_errors(
    distances: Sequence[float],
    *,
    body_radius: float,
    bearings: Sequence[float],
    range_m: float,
    optimal_distance: float,
    use: Sequence[int] = DEFAULT_USE,
    aperture_rad: float = DEFAULT_APERTURE_RAD,
) -> Tuple[float, float, bool]:
    """One-off form of `Estimator` (builds the geometry on every call)."""
    return Estimator(body_radius=body_radius, bearings=bearings, range_m=range_m,
                     optimal_distance=optimal_distance, use=use, aperture_rad=aperture_rad)(distances)
