"""One-dimensional tilings: uniform, logarithmic and explicit-edge (offset) tilings.

Every tiling has `n` tiles and `n + 1` increasing `edges`; values outside
`[edges[0], edges[-1]]` clamp to the edge tiles. Interfaces pinned in
docs/architecture.md ("Tilings and features"):

* uniform: `index = clip(floor((x - low) / width), 0, n - 1)`, centres `low + (i + 0.5) * width`;
* log (and explicit-edge): index = number of inner edges `<= x`
  (`numpy.searchsorted(inner_edges, x, side="right")`), centre = tile midpoint.

Scalar `index` calls use Python arithmetic / `bisect` (a fraction of a microsecond);
`indices` is the vectorised numpy form. Both give the same result.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray


class Tiling(Protocol):
    """What every 1-D tiling offers (used by the grid coders)."""

    @property
    def n(self) -> int: ...

    @property
    def edges(self) -> NDArray[np.float64]: ...

    def index(self, x: float) -> int: ...

    def indices(self, x: ArrayLike) -> NDArray[np.intp]: ...

    def centre(self, i: int) -> float: ...


def _check_not_nan(x: float) -> None:
    if x != x:
        raise ValueError("tiling input is NaN")


@dataclass(frozen=True)
class UniformTiling:
    """`n` equal tiles over `[low, high]`; values outside clamp to the edge tiles."""

    low: float
    """Lower edge of the first tile."""
    high: float
    """Upper edge of the last tile."""
    n: int
    """Number of tiles (>= 1)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.high > self.low):
            raise ValueError(f"uniform tiling needs finite low < high, got [{self.low}, {self.high}]")
        if int(self.n) != self.n or self.n < 1:
            raise ValueError(f"uniform tiling needs an integer n >= 1, got {self.n}")

    @property
    def width(self) -> float:
        """Width of every tile."""
        return (self.high - self.low) / self.n

    @property
    def edges(self) -> NDArray[np.float64]:
        """The `n + 1` tile edges, `low` to `high`."""
        edges = self.low + np.arange(self.n + 1) * self.width
        edges[-1] = self.high
        return edges

    def index(self, x: float) -> int:
        """Tile index of scalar `x`: `clip(floor((x - low) / width), 0, n - 1)`."""
        _check_not_nan(x)
        q = (x - self.low) / self.width
        if q <= 0.0:
            return 0
        if q >= self.n:
            return self.n - 1
        return min(int(q), self.n - 1)

    def indices(self, x: ArrayLike) -> NDArray[np.intp]:
        """Vectorised `index`."""
        values = np.asarray(x, dtype=np.float64)
        if np.isnan(values).any():
            raise ValueError("tiling input is NaN")
        q = np.floor((values - self.low) / self.width)
        return np.clip(q, 0, self.n - 1).astype(np.intp)

    def centre(self, i: int) -> float:
        """Centre of tile `i`: `low + (i + 0.5) * width`."""
        if not 0 <= i < self.n:
            raise IndexError(f"tile index {i} outside [0, {self.n})")
        return self.low + (i + 0.5) * self.width

    @property
    def centres(self) -> NDArray[np.float64]:
        """Centres of all tiles."""
        return self.low + (np.arange(self.n) + 0.5) * self.width


class _EdgeIndexing:
    """Index / centre logic shared by tilings defined by explicit edges (`self._edges`)."""

    _edges: NDArray[np.float64]
    _inner: list[float]

    @property
    def n(self) -> int:
        return len(self._edges) - 1

    @property
    def edges(self) -> NDArray[np.float64]:
        """The `n + 1` tile edges (a copy)."""
        return self._edges.copy()

    def index(self, x: float) -> int:
        """Tile index of scalar `x`: the number of inner edges `<= x`."""
        _check_not_nan(x)
        return bisect.bisect_right(self._inner, x)

    def indices(self, x: ArrayLike) -> NDArray[np.intp]:
        """Vectorised `index` (`numpy.searchsorted(inner_edges, x, side="right")`)."""
        values = np.asarray(x, dtype=np.float64)
        if np.isnan(values).any():
            raise ValueError("tiling input is NaN")
        return np.searchsorted(self._edges[1:-1], values, side="right").astype(np.intp)

    def centre(self, i: int) -> float:
        """Midpoint of tile `i`."""
        if not 0 <= i < self.n:
            raise IndexError(f"tile index {i} outside [0, {self.n})")
        return float(0.5 * (self._edges[i] + self._edges[i + 1]))

    @property
    def centres(self) -> NDArray[np.float64]:
        """Midpoints of all tiles."""
        return 0.5 * (self._edges[:-1] + self._edges[1:])

    @property
    def widths(self) -> NDArray[np.float64]:
        """Width of every tile."""
        return np.diff(self._edges)


def _set_edges(obj: object, edges: NDArray[np.float64]) -> None:
    edges = np.array(edges, dtype=np.float64)
    edges.setflags(write=False)
    object.__setattr__(obj, "_edges", edges)
    object.__setattr__(obj, "_inner", edges[1:-1].tolist())


@dataclass(frozen=True, eq=False)
class EdgeTiling(_EdgeIndexing):
    """A tiling given by its strictly increasing edges (used for offset copies of other tilings)."""

    edge_values: tuple[float, ...]
    """The `n + 1` strictly increasing tile edges."""

    def __post_init__(self) -> None:
        edges = np.asarray(self.edge_values, dtype=np.float64)
        if edges.ndim != 1 or len(edges) < 2 or not np.all(np.isfinite(edges)):
            raise ValueError("edge tiling needs at least two finite edges")
        if not np.all(np.diff(edges) > 0):
            raise ValueError("edge tiling needs strictly increasing edges")
        _set_edges(self, edges)


def _side_sum(g: float, k: int, odd: bool) -> float:
    """Outer-edge distance in units of w0 (minus w0/2 for odd n) for growth g."""
    powers = range(1, k + 1) if odd else range(k)
    return sum(g**j for j in powers)


def solve_log_growth(n: int, half_range: float, finest_width: float) -> float:
    """Growth factor `g > 1` that puts the outermost log-tiling edge at `centre ± half_range`.

    Odd `n`: `w0/2 + w0 (g + ... + g^k) = R`, `k = (n-1)/2`; even `n`: `w0 (1 + g + ... + g^(k-1)) = R`,
    `k = n/2`. Solved by bisection (the sum is increasing in `g`). Raises ValueError when the
    parameters cannot give `g > 1` (R too small for k tiles of width >= w0) or when n < 3.
    """
    if int(n) != n or n < 3:
        raise ValueError(f"log tiling needs n >= 3 tiles (the growth is undetermined below), got {n}")
    if not (finest_width > 0 and math.isfinite(half_range) and math.isfinite(finest_width)):
        raise ValueError(f"log tiling needs finite finest_width > 0, got {finest_width}")
    odd = n % 2 == 1
    k = (n - 1) // 2 if odd else n // 2
    target = (half_range - finest_width / 2) / finest_width if odd else half_range / finest_width
    if not target > k:
        minimum = finest_width * (k + 0.5 if odd else k)
        raise ValueError(
            f"log tiling with n={n}, finest_width={finest_width} needs half_range > {minimum} "
            f"for a growth factor g > 1 (got half_range={half_range})"
        )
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


@dataclass(frozen=True, eq=False)
class LogTiling(_EdgeIndexing):
    """`n` tiles symmetric around `centre`, finest (`finest_width`) there, growing by `growth` outward.

    Odd `n`: a central tile `[c - w0/2, c + w0/2]` and `k = (n-1)/2` tiles per side of widths
    `w0 g, ..., w0 g^k`; even `n`: an edge at `c` and `k = n/2` tiles per side of widths
    `w0, ..., w0 g^(k-1)`. The outermost edges are exactly `c ± half_range`; values beyond clamp.
    """

    n_tiles: int
    """Number of tiles (>= 3)."""
    centre_value: float
    """Symmetry centre `c` (where the finest tile sits)."""
    half_range: float
    """Half-range `R`: the outer edges are at `c ± R`."""
    finest_width: float
    """Width `w0` of the finest tile(s) next to `c`."""
    growth: float = field(init=False)
    """Geometric growth factor `g > 1`, solved from the other parameters."""

    def __post_init__(self) -> None:
        g = solve_log_growth(self.n_tiles, self.half_range, self.finest_width)
        object.__setattr__(self, "growth", g)
        n, c, w0 = self.n_tiles, self.centre_value, self.finest_width
        if n % 2 == 1:
            k = (n - 1) // 2
            widths = w0 * g ** np.arange(1, k + 1)
            offsets = w0 / 2 + np.concatenate(([0.0], np.cumsum(widths)))
            mirror = np.concatenate((c - offsets[::-1], c + offsets))
        else:
            k = n // 2
            widths = w0 * g ** np.arange(k)
            offsets = np.cumsum(widths)
            mirror = np.concatenate((c - offsets[::-1], [c], c + offsets))
        mirror[0], mirror[-1] = c - self.half_range, c + self.half_range
        if not np.all(np.diff(np.diff(mirror)[n // 2 :]) > 0):
            raise ValueError(f"log tiling growth g={g} is too close to 1 for strictly growing tiles")
        _set_edges(self, mirror)

    def __repr__(self) -> str:
        return (
            f"LogTiling(n_tiles={self.n_tiles}, centre_value={self.centre_value}, "
            f"half_range={self.half_range}, finest_width={self.finest_width}, growth={self.growth:.6g})"
        )


def offset_tiling(tiling: Tiling, fraction: float) -> EdgeTiling:
    """Copy of `tiling` whose inner edges move right by `fraction` of the tile to their right.

    Outer edges stay put (so clamping is unchanged); `fraction` in `[0, 1)` keeps the edges
    strictly increasing. For a uniform tiling this is a plain shift by `fraction * width`.
    """
    if not 0.0 <= fraction < 1.0:
        raise ValueError(f"offset fraction must be in [0, 1), got {fraction}")
    edges = tiling.edges
    shifted = edges.copy()
    shifted[1:-1] = edges[1:-1] + fraction * (edges[2:] - edges[1:-1])
    return EdgeTiling(tuple(shifted.tolist()))
