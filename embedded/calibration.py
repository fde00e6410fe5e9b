"""IR intensity <-> distance, piecewise linear both ways (SPEC section 3, issue 5 point 4).

The e-puck firmware reports intensities (0-4095, higher = nearer). The default table is the
Webots e-puck curve (distance 0 -> 4095 ... 0.07 m -> 67) with its distances stretched by
0.15 / 0.07 to the simulator's 0.15 m cone range, so "as far as the cone sees" maps to the
curve's faintest value. Intensities below the last table value mean "nothing" (`inf`);
distances beyond the last table distance give intensity 0. A real robot ships its own table
in the weights file (same shape: increasing distances, decreasing intensities).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import Any, Dict, List, Sequence

MAX_INTENSITY = 4095
"""Largest value of the e-puck's 12-bit IR reading."""

WEBOTS_DISTANCES_M = (0.0, 0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07)
"""Distances of the Webots e-puck lookup table (SPEC section 3), metres."""
WEBOTS_INTENSITIES = (4095, 2133, 1466, 601, 384, 235, 158, 120, 104, 67)
"""Intensities of the Webots e-puck lookup table (SPEC section 3), rounded to integers."""
SIM_RANGE_M = 0.15
"""The simulator's IR cone range: the default table's largest distance."""
STRETCH = SIM_RANGE_M / 0.07
"""Factor applied to the Webots distances for the default table."""


class Calibration:
    """Monotone piecewise-linear map between IR intensity and sensor distance."""

    __slots__ = ("distances_m", "intensities", "_neg_intensities")

    def __init__(self, distances_m: Sequence[float], intensities: Sequence[float]):
        d = [float(x) for x in distances_m]
        v = [float(x) for x in intensities]
        if len(d) != len(v) or len(d) < 2:
            raise ValueError("calibration needs two equally long lists of at least 2 points")
        if not all(math.isfinite(x) for x in d + v):
            raise ValueError("calibration values must be finite")
        if d[0] < 0.0 or any(b <= a for a, b in zip(d, d[1:])):
            raise ValueError("calibration distances must be >= 0 and strictly increasing")
        if v[-1] < 0.0 or v[0] > MAX_INTENSITY or any(b >= a for a, b in zip(v, v[1:])):
            raise ValueError("calibration intensities must lie in [0, 4095] and strictly decrease")
        self.distances_m = d
        self.intensities = v
        self._neg_intensities = [-x for x in v]

    @property
    def range_m(self) -> float:
        """Largest calibrated distance (the faintest intensity's distance)."""
        return self.distances_m[-1]

    def intensity_to_distance(self, intensity: float) -> float:
        """Distance (m) of a reading; `inf` below the faintest table intensity ("nothing")."""
        v, d = self.intensities, self.distances_m
        if intensity >= v[0]:
            return d[0]
        if intensity <= v[-1]:
            return d[-1] if intensity == v[-1] else math.inf
        j = bisect_right(self._neg_intensities, -intensity)  # v[j-1] >= intensity > v[j]
        t = (v[j - 1] - intensity) / (v[j - 1] - v[j])
        return d[j - 1] + t * (d[j] - d[j - 1])

    def distance_to_intensity(self, distance_m: float) -> float:
        """Intensity of an object at `distance_m`; 0 beyond the last table distance (or `inf`)."""
        v, d = self.intensities, self.distances_m
        if distance_m <= d[0]:
            return v[0]
        if distance_m >= d[-1]:
            return v[-1] if distance_m == d[-1] else 0.0
        j = bisect_right(d, distance_m)  # d[j-1] <= distance < d[j]
        t = (distance_m - d[j - 1]) / (d[j] - d[j - 1])
        return v[j - 1] + t * (v[j] - v[j - 1])

    def distances(self, intensities: Sequence[float]) -> List[float]:
        """`intensity_to_distance` of every reading."""
        return [self.intensity_to_distance(x) for x in intensities]

    def readings(self, distances_m: Sequence[float]) -> List[int]:
        """Integer readings (as the firmware sends them) for sensor distances: rounded intensities."""
        return [int(round(self.distance_to_intensity(x))) for x in distances_m]

    def to_dict(self) -> Dict[str, Any]:
        """The weights-file form `{"distance_m": [...], "intensity": [...]}`."""
        return {"distance_m": list(self.distances_m), "intensity": list(self.intensities)}

    @classmethod
    def from_dict(cls, table: Dict[str, Any]) -> "Calibration":
        """Inverse of `to_dict` (raises ValueError on a malformed table)."""
        return cls(table["distance_m"], table["intensity"])


def default_calibration() -> Calibration:
    """Webots curve stretched to the simulator's 0.15 m range."""
    return Calibration([d * STRETCH for d in WEBOTS_DISTANCES_M], [float(v) for v in WEBOTS_INTENSITIES])
