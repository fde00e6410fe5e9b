"""Contacts of one control period, and the Pymunk callbacks that record them.

`ContactRecorder` (internal to `World`) is installed with ``space.on_collision`` begin/separate
callbacks for robot-robot and robot-wall pairs. It keeps the pairs touching now and the pairs that
touched at any time during the current period (touching at its start, or began during it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymunk


@dataclass(frozen=True)
class Contacts:
    """Contacts that existed at any time during one control period."""

    pairs: tuple[tuple[int, int], ...]
    """Robot-robot pairs (i, j), i < j, sorted."""
    wall: np.ndarray
    """(N,) bool, read-only: robot i touched a wall."""

    @property
    def robot(self) -> np.ndarray:
        """(N,) bool: robot i touched another robot."""
        touched = np.zeros(self.wall.shape[0], dtype=bool)
        for i, j in self.pairs:
            touched[i] = touched[j] = True
        return touched

    @property
    def any(self) -> bool:
        """True if there was any contact."""
        return bool(self.pairs) or bool(self.wall.any())


class ContactRecorder:
    """Pymunk begin/separate callbacks of one Space: touching pairs now and during the current period."""

    def __init__(self, shape_index: dict[pymunk.Shape, int], n_robots: int) -> None:
        self.shape_index = shape_index
        self.touching_pairs: set[tuple[int, int]] = set()
        self.touching_walls: dict[int, int] = {}
        self.period_pairs: set[tuple[int, int]] = set()
        self.period_walls: set[int] = set()
        self.touch_count = np.zeros(n_robots, dtype=np.int64)
        self.n_touching = 0

    def _robots(self, arbiter: pymunk.Arbiter) -> tuple[int | None, int | None]:
        shape_a, shape_b = arbiter.shapes
        return self.shape_index.get(shape_a), self.shape_index.get(shape_b)

    def _touch(self, i: int, delta: int) -> None:
        self.touch_count[i] += delta
        self.n_touching += delta

    def begin_robot(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        i, j = self._robots(arbiter)
        pair = (min(i, j), max(i, j))
        self.touching_pairs.add(pair)
        self.period_pairs.add(pair)
        self._touch(i, 1)
        self._touch(j, 1)

    def separate_robot(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        i, j = self._robots(arbiter)
        pair = (min(i, j), max(i, j))
        if pair in self.touching_pairs:
            self.touching_pairs.discard(pair)
            self._touch(i, -1)
            self._touch(j, -1)

    def begin_wall(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        i, j = self._robots(arbiter)
        robot = i if i is not None else j
        self.touching_walls[robot] = self.touching_walls.get(robot, 0) + 1
        self.period_walls.add(robot)
        self._touch(robot, 1)

    def separate_wall(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        i, j = self._robots(arbiter)
        robot = i if i is not None else j
        count = self.touching_walls.get(robot, 0)
        if count > 0:
            if count == 1:
                del self.touching_walls[robot]
            else:
                self.touching_walls[robot] = count - 1
            self._touch(robot, -1)

    def start_period(self) -> None:
        """Forget finished contacts; contacts still touching belong to the new period too."""
        if self.period_pairs or self.touching_pairs:
            self.period_pairs = set(self.touching_pairs)
        if self.period_walls or self.touching_walls:
            self.period_walls = set(self.touching_walls)
