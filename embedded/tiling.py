"""One-dimensional tilings rebuilt from a weights file, and the feature-index arithmetic.

Pinned in docs/architecture.md ("Tilings and features"):

* uniform (`low`, `high`, `n`): `index = clip(floor((x - low) / width), 0, n - 1)`;
* log and explicit edges: index = number of inner edges `<= x` (`bisect_right`), so values
  outside the outer edges clamp to the edge tiles;
* `state_index = i_distance * n_angle + i_angle`,
  `feature_index = state_index * n_actions + action_index`,
  `action_index = i_left * n_right + i_right`.

A tiling *spec* is the plain dict stored in the weights file:
`{"kind": "uniform"|"log", "n": ..., "inner_edges": [...], ...parameters}`.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from typing import Any, Dict, List, Sequence, Tuple

KINDS = ("uniform", "log")
"""Tiling kinds a weights file may name."""


class Tiling1D:
    """A 1-D tiling: `n` tiles, `index(x)` as pinned for its kind."""

    __slots__ = ("kind", "n", "inner_edges", "_low", "_width")

    def __init__(self, kind: str, n: int, inner_edges: Sequence[float], low: float = 0.0, width: float = 1.0):
        self.kind = kind
        self.n = n
        self.inner_edges = [float(e) for e in inner_edges]
        self._low = low
        self._width = width

    def index(self, x: float) -> int:
        """Tile index of `x` (NaN is rejected with ValueError)."""
        if x != x:
            raise ValueError("tiling input is NaN")
        if self.kind == "uniform":
            q = (x - self._low) / self._width
            if q <= 0.0:
                return 0
            if q >= self.n:
                return self.n - 1
            return min(int(q), self.n - 1)
        return bisect_right(self.inner_edges, x)


def uniform_edges(low: float, high: float, n: int) -> List[float]:
    """The `n - 1` inner edges `low + i * width` of a uniform tiling."""
    width = (high - low) / n
    return [low + i * width for i in range(1, n)]


def uniform_spec(low: float, high: float, n: int) -> Dict[str, Any]:
    """Weights-file spec of a uniform tiling of `n` tiles over `[low, high]`."""
    return {"kind": "uniform", "n": n, "low": low, "high": high, "inner_edges": uniform_edges(low, high, n)}


def _side_sum(g: float, k: int, odd: bool) -> float:
    powers = range(1, k + 1) if odd else range(k)
    return sum(g**j for j in powers)


def log_growth(n: int, half_range: float, finest_width: float) -> float:
    """Growth `g > 1` putting the outermost log edge at `c +- half_range` (bisection).

    Odd `n`: `w0/2 + w0 (g + ... + g^k) = R`, `k = (n-1)/2`; even: `w0 (1 + ... + g^(k-1)) = R`.
    """
    if n < 3:
        raise ValueError("log tiling needs n >= 3, got %r" % (n,))
    if not (finest_width > 0.0 and math.isfinite(half_range) and math.isfinite(finest_width)):
        raise ValueError("log tiling needs a finite finest_width > 0")
    odd = n % 2 == 1
    k = (n - 1) // 2 if odd else n // 2
    target = (half_range - finest_width / 2.0) / finest_width if odd else half_range / finest_width
    if not target > k:
        raise ValueError("log tiling half_range %r too small for %d tiles of width >= %r" % (half_range, n, finest_width))
    low, high = 1.0, max(2.0, target)
    for _ in range(200):
        mid = 0.5 * (low + high)
        if mid in (low, high):
            break
        if _side_sum(mid, k, odd) < target:
            low = mid
        else:
            high = mid
    return 0.5 * (low + high)


def log_edges(n: int, center: float, half_range: float, finest_width: float) -> List[float]:
    """The `n - 1` inner edges of the pinned symmetric log tiling."""
    g = log_growth(n, half_range, finest_width)
    if n % 2 == 1:
        k = (n - 1) // 2
        offsets = [finest_width / 2.0]
        for j in range(1, k):
            offsets.append(offsets[-1] + finest_width * g**j)
        return [center - o for o in reversed(offsets)] + [center + o for o in offsets]
    k = n // 2
    offsets = []
    total = 0.0
    for j in range(k - 1):
        total += finest_width * g**j
        offsets.append(total)
    return [center - o for o in reversed(offsets)] + [center] + [center + o for o in offsets]


def log_spec(n: int, center: float, half_range: float, finest_width: float) -> Dict[str, Any]:
    """Weights-file spec of the pinned log tiling."""
    return {
        "kind": "log",
        "n": n,
        "center": center,
        "half_range": half_range,
        "finest_width": finest_width,
        "inner_edges": log_edges(n, center, half_range, finest_width),
    }


def tiling_from_spec(spec: Dict[str, Any]) -> Tiling1D:
    """Build a `Tiling1D` from a validated spec (see `embedded.weights`)."""
    kind, n = spec["kind"], spec["n"]
    if kind == "uniform":
        return Tiling1D(kind, n, spec["inner_edges"], spec["low"], (spec["high"] - spec["low"]) / n)
    if kind == "log":
        return Tiling1D(kind, n, spec["inner_edges"])
    raise ValueError("unknown tiling kind %r (known: %s)" % (kind, ", ".join(KINDS)))


def state_index(i_distance: int, i_angle: int, n_angle: int) -> int:
    """`i_distance * n_angle + i_angle`."""
    return i_distance * n_angle + i_angle


def action_index(i_left: int, i_right: int, n_right: int) -> int:
    """`i_left * n_right + i_right`."""
    return i_left * n_right + i_right


def feature_index(state: int, action: int, n_actions: int) -> int:
    """`state * n_actions + action` (one-hot feature of a state-action pair)."""
    return state * n_actions + action


class StateGrid:
    """2-D state grid: (distance_error, angular_error) -> state index."""

    __slots__ = ("distance", "angle", "n_states")

    def __init__(self, distance: Tiling1D, angle: Tiling1D):
        self.distance = distance
        self.angle = angle
        self.n_states = distance.n * angle.n

    def index(self, distance_error: float, angular_error: float) -> int:
        """State index of an error pair."""
        return self.distance.index(distance_error) * self.angle.n + self.angle.index(angular_error)

    def unravel(self, state: int) -> Tuple[int, int]:
        """(i_distance, i_angle) of a state index."""
        return divmod(state, self.angle.n)
