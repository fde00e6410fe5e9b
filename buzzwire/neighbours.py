"""Exact "points near the loop" look-up: a uniform grid over the wire and wall points.

Every quantity the env computes per step only involves points within a fixed radius of the
loop centre (proof in :class:`NeighbourGrid`), so the env evaluates them on the points of the
3 x 3 grid cells around the centre instead of on all ~2000 points.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np


class Neighbourhood(NamedTuple):
    """Points of the 3 x 3 cells around one grid cell: the wire points first, then the wall points."""

    x: np.ndarray
    """x of the points: ``n_wire`` wire points (ascending wire index), then the wall points."""
    y: np.ndarray
    """y of the points, same order."""
    n_wire: int
    """How many of the points are wire points."""
    wire_index: np.ndarray
    """Ascending wire indices of the wire points (int64)."""
    linked: np.ndarray
    """features.linked_segments(wire_index): True where positions k, k+1 are joined by a segment."""


class NeighbourGrid:
    """Grid of square cells of side ``radius`` over a wire and its walls.

    Claim: every point within ``radius`` of a position q lies in the 3 x 3 block of cells
    around q's cell. Proof: if |p - q| <= radius then |p_x - q_x| <= radius, so
    floor(p_x / radius) differs from floor(q_x / radius) by at most 1; the same for y.
    The env uses ``radius = max(corner reach + r_wire, distance_roi) + longest wire segment``:
    a point that can hit a corner is within corner reach + r_wire; an edge or ROI crossing
    needs both ends of its segment, each within the reach (or rho) plus one segment length.
    The neighbourhood of a cell is built on first use and cached for the episode.
    """

    def __init__(self, wire: np.ndarray, walls: np.ndarray, radius: float) -> None:
        if radius <= 0.0:
            raise ValueError(f"radius must be positive, got {radius}")
        self.radius = radius
        self._wire = wire
        self._walls = walls
        self._wire_cells = np.floor(wire / radius).astype(np.int64)
        self._wall_cells = np.floor(walls / radius).astype(np.int64)
        self._cache: dict[tuple[int, int], Neighbourhood] = {}

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """Grid cell (i, j) containing the position (x, y)."""
        return math.floor(x / self.radius), math.floor(y / self.radius)

    def around(self, x: float, y: float) -> Neighbourhood:
        """Wire and wall points of the 3 x 3 cells around the cell of (x, y)."""
        key = self.cell(x, y)
        found = self._cache.get(key)
        if found is None:
            found = self._build(key)
            self._cache[key] = found
        return found

    def _build(self, key: tuple[int, int]) -> Neighbourhood:
        i, j = key
        near_wire = np.flatnonzero(
            (np.abs(self._wire_cells[:, 0] - i) <= 1) & (np.abs(self._wire_cells[:, 1] - j) <= 1)
        )
        near_wall = (np.abs(self._wall_cells[:, 0] - i) <= 1) & (np.abs(self._wall_cells[:, 1] - j) <= 1)
        points = np.concatenate((self._wire[near_wire], self._walls[near_wall]))
        return Neighbourhood(
            x=points[:, 0].copy(),
            y=points[:, 1].copy(),
            n_wire=len(near_wire),
            wire_index=near_wire,
            linked=near_wire[1:] == near_wire[:-1] + 1,
        )
