"""Two-dimensional grid coders composing two 1-D tilings (pinned: `index = i0 * n1 + i1`).

`GridCoder` is one grid (the state grid, or the (left, right) action grid);
`OffsetGridCoder` stacks several offset copies of a grid (tiles3-style displacements
`t * (1, 3) / n_tilings` of the local tile width) and returns one active index per copy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formation.learners.tilings import Tiling, offset_tiling


@dataclass(frozen=True, eq=False)
class GridCoder:
    """The product of two 1-D tilings; cell `(i0, i1)` has index `i0 * n1 + i1`."""

    first: Tiling
    """Tiling of the first coordinate (the distance error, or the left wheel speed)."""
    second: Tiling
    """Tiling of the second coordinate (the angular error, or the right wheel speed)."""

    @property
    def n(self) -> int:
        """Number of cells, `n0 * n1`."""
        return self.first.n * self.second.n

    @property
    def shape(self) -> tuple[int, int]:
        """`(n0, n1)`."""
        return (self.first.n, self.second.n)

    def index(self, x0: float, x1: float) -> int:
        """Cell index of the point `(x0, x1)`."""
        return self.first.index(x0) * self.second.n + self.second.index(x1)

    def indices(self, points: ArrayLike) -> NDArray[np.intp]:
        """Vectorised `index` for an `(N, 2)` array of points."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return self.first.indices(pts[:, 0]) * self.second.n + self.second.indices(pts[:, 1])

    def unravel(self, index: int) -> tuple[int, int]:
        """`(i0, i1)` of a cell index."""
        if not 0 <= index < self.n:
            raise IndexError(f"cell index {index} outside [0, {self.n})")
        return divmod(int(index), self.second.n)

    def centre(self, index: int) -> tuple[float, float]:
        """Centre `(x0, x1)` of a cell."""
        i0, i1 = self.unravel(index)
        return (self.first.centre(i0), self.second.centre(i1))

    @property
    def centres(self) -> NDArray[np.float64]:
        """`(n, 2)` centres of all cells, in index order."""
        c0 = np.array([self.first.centre(i) for i in range(self.first.n)])
        c1 = np.array([self.second.centre(i) for i in range(self.second.n)])
        return np.stack(np.meshgrid(c0, c1, indexing="ij"), axis=-1).reshape(-1, 2)


@dataclass(frozen=True, eq=False)
class OffsetGridCoder:
    """`n_tilings` offset copies of a grid; copy `t` owns indices `[t * n_cells, (t + 1) * n_cells)`.

    Copy `t` shifts the inner edges of the first tiling by `(t / n_tilings) mod 1` and of the
    second by `(3 t / n_tilings) mod 1` of the local tile width (tiles3's asymmetric
    displacement). Copy 0 is the base grid itself.
    """

    base: GridCoder
    """The unshifted grid."""
    n_tilings: int
    """Number of offset copies (>= 1); a power of two >= 4 gives distinct 2-D offsets."""
    grids: tuple[GridCoder, ...] = field(init=False)
    """The copies, `grids[0] is base`."""

    def __post_init__(self) -> None:
        if int(self.n_tilings) != self.n_tilings or self.n_tilings < 1:
            raise ValueError(f"n_tilings must be an integer >= 1, got {self.n_tilings}")
        grids = [self.base]
        for t in range(1, self.n_tilings):
            f0 = (t / self.n_tilings) % 1.0
            f1 = (3 * t / self.n_tilings) % 1.0
            grids.append(
                GridCoder(offset_tiling(self.base.first, f0), offset_tiling(self.base.second, f1))
            )
        object.__setattr__(self, "grids", tuple(grids))

    @property
    def n(self) -> int:
        """Total number of indices over all copies."""
        return self.n_tilings * self.base.n

    def active(self, x0: float, x1: float) -> list[int]:
        """One active index per copy, in copy order."""
        n_cells = self.base.n
        return [t * n_cells + grid.index(x0, x1) for t, grid in enumerate(self.grids)]
