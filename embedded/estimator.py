"""8 sensor distances -> (distance_error, angular_error, lost). PINNED: the simulator does the same.

Algorithm (docs/embedded.md):
* only sensors in `use` count (default ps0, ps1, ps2, ps5, ps6, ps7: the rear pair sees the
  robot behind); `lost` = none of them sees anything (all `inf`);
* activation `a_k = max(0, 1 - d_k / range_m)` (0 for `inf`; the clamp only matters for a
  finite reading beyond `range_m`, which calibrated readings never give);
* distance = `min_k d_k + 2 * body_radius` (surface gap -> centre-to-centre);
* bearing = `atan2(sum_k a_k sin b_k, sum_k a_k cos b_k)`, summed in sensor index order;
* `distance_error = distance - optimal_distance`, `angular_error = bearing`; both 0.0 when lost.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Sequence, Tuple

DEFAULT_BEARINGS_DEG = (-17.0, -49.0, -90.0, -153.0, 153.0, 90.0, 49.0, 17.0)
"""Bearings of ps0..ps7, degrees CCW from forward (SPEC section 3)."""
DEFAULT_BEARINGS_RAD = tuple(math.radians(b) for b in DEFAULT_BEARINGS_DEG)
"""Bearings of ps0..ps7 in radians."""
DEFAULT_USE = (0, 1, 2, 5, 6, 7)
"""Sensors that look at the robot in front by default."""
BODY_RADIUS_M = 0.037
"""Pinned e-puck body radius (docs/architecture.md)."""


def estimate_errors(
    distances: Sequence[float],
    *,
    body_radius: float,
    bearings: Sequence[float],
    range_m: float,
    optimal_distance: float,
    use: Sequence[int] = DEFAULT_USE,
) -> Tuple[float, float, bool]:
    """Reference form of the pinned estimator (computes sin/cos on every call)."""
    nearest = math.inf
    s = 0.0
    c = 0.0
    for k in use:
        d = distances[k]
        if d < nearest:
            nearest = d
        a = 1.0 - d / range_m  # -inf for inf: skipped like any non-positive activation
        if a > 0.0:
            s += a * math.sin(bearings[k])
            c += a * math.cos(bearings[k])
    if nearest == math.inf:
        return 0.0, 0.0, True
    return nearest + 2.0 * body_radius - optimal_distance, math.atan2(s, c), False


class Estimator:
    """The pinned estimator with sines and cosines precomputed (same arithmetic, same results)."""

    __slots__ = ("body_radius", "range_m", "optimal_distance", "use", "_terms", "_offset")

    def __init__(
        self,
        *,
        body_radius: float,
        bearings: Sequence[float],
        range_m: float,
        optimal_distance: float,
        use: Sequence[int] = DEFAULT_USE,
    ):
        if len(bearings) != 8:
            raise ValueError("the e-puck has 8 IR bearings, got %d" % len(bearings))
        if not range_m > 0.0:
            raise ValueError("range_m must be > 0")
        self.body_radius = body_radius
        self.range_m = range_m
        self.optimal_distance = optimal_distance
        self.use = tuple(use)
        self._terms = tuple((k, math.sin(bearings[k]), math.cos(bearings[k])) for k in self.use)
        self._offset = 2.0 * body_radius

    @classmethod
    def from_dict(cls, params: Dict[str, Any]) -> "Estimator":
        """From the weights file's `estimator` section."""
        return cls(
            body_radius=params["body_radius_m"],
            bearings=params["bearings_rad"],
            range_m=params["range_m"],
            optimal_distance=params["optimal_distance_m"],
            use=params["use"],
        )

    def __call__(self, distances: Sequence[float]) -> Tuple[float, float, bool]:
        """(distance_error, angular_error, lost) of 8 sensor distances (m, `inf` = nothing)."""
        inf = math.inf
        nearest = inf
        s = 0.0
        c = 0.0
        range_m = self.range_m
        for k, sin_b, cos_b in self._terms:
            d = distances[k]
            if d < nearest:
                nearest = d
            a = 1.0 - d / range_m
            if a > 0.0:
                s += a * sin_b
                c += a * cos_b
        if nearest == inf:
            return 0.0, 0.0, True
        return nearest + self._offset - self.optimal_distance, math.atan2(s, c), False
