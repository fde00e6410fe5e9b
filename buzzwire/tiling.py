"""From the env's one-hot feature observation to the sparse (state-row) features of GQ(lambda).

The BuzzWire-v1/v3 observation is four concatenated one-hot blocks [d_BD | d_AC | theta | phi].
A d_BD or d_AC block is all zeros when the wire does not cross that edge; that "no crossing"
gets its own value, so block k of size n_k has n_k + 1 values (the last one is "none").

A *tiling* here is a tuple of block numbers whose values are joined into one index (a tabular
grid over those blocks); a :class:`FeatureTiler` holds one or several tilings and returns one
active row per tiling. The GQ(lambda) feature of (state, action) is ``row * n_actions + action``
with value 1, so ``Q(s, a) = sum of theta[row, a]`` over the active rows.

Named choices (``TILINGS``), measured in docs/buzzwire-training.md:

* ``concat``: the thesis' concatenated one-hots as linear features, one tiling per block.
* ``joint``: one joint grid d_BD x d_AC x phi (theta left out; the thesis found it useless).
* ``joint_theta``: one joint grid over all four blocks.
* ``joint_pairs``: the joint grid plus the three pairwise grids of d_BD, d_AC, phi.
* ``concat_joint_pairs``: ``concat`` and ``joint_pairs`` stacked (generalisation of the linear
  blocks plus the discrimination of the grids).
* ``singles_joint_pairs``: the same without the theta block (no tiling sees theta).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

BLOCK_NAMES = ("d_bd", "d_ac", "theta", "phi")
"""The env's one-hot blocks, in observation order."""

TILINGS: dict[str, tuple[tuple[int, ...], ...]] = {
    "concat": ((0,), (1,), (2,), (3,)),
    "joint": ((0, 1, 3),),
    "joint_theta": ((0, 1, 2, 3),),
    "joint_pairs": ((0, 1, 3), (0, 1), (0, 3), (1, 3)),
    "concat_joint_pairs": ((0,), (1,), (2,), (3,), (0, 1, 3), (0, 1), (0, 3), (1, 3)),
    "singles_joint_pairs": ((0,), (1,), (3,), (0, 1, 3), (0, 1), (0, 3), (1, 3)),
}
"""Tiling choice name (scenario ``learner.tiling``) -> the blocks joined by each tiling."""


def block_values(active_bits: Sequence[int], sizes: Sequence[int]) -> tuple[int, ...]:
    """Value of each one-hot block from the positions of the set bits of the observation.

    ``active_bits`` are the indices of the 1s in the concatenated observation (at most one per
    block); block k's value is the position of its bit inside the block, or ``sizes[k]``
    ("none") if the block has no bit set.
    """
    values = list(sizes)
    start = 0
    k = 0
    for bit in sorted(active_bits):
        while bit >= start + sizes[k]:
            start += sizes[k]
            k += 1
            if k == len(sizes):
                raise ValueError(f"bit {bit} is outside the {sum(sizes)} observation bits")
        if values[k] != sizes[k]:
            raise ValueError(f"block {k} has more than one bit set")
        values[k] = bit - start
    return tuple(values)


@dataclass(frozen=True)
class FeatureTiler:
    """Joins one-hot block values into one active row per tiling."""

    sizes: tuple[int, ...]
    """Sizes of the env's one-hot blocks (env.config.feature_sizes); each gets one extra 'none' value."""
    tilings: tuple[tuple[int, ...], ...]
    """Each tiling is the tuple of block numbers it joins (row-major, first block slowest)."""

    def __post_init__(self) -> None:
        if not self.tilings:
            raise ValueError("a FeatureTiler needs at least one tiling")
        for tiling in self.tilings:
            if not tiling or len(set(tiling)) != len(tiling):
                raise ValueError(f"tiling {tiling} must name distinct blocks")
            if min(tiling) < 0 or max(tiling) >= len(self.sizes):
                raise ValueError(f"tiling {tiling} names a block outside 0..{len(self.sizes) - 1}")

    @classmethod
    def named(cls, name: str, sizes: Sequence[int]) -> FeatureTiler:
        """The tiler of a ``TILINGS`` name over blocks of the given sizes."""
        if name not in TILINGS:
            raise ValueError(f"unknown tiling {name!r}; choose one of {sorted(TILINGS)}")
        return cls(tuple(int(s) for s in sizes), TILINGS[name])

    @cached_property
    def tiling_sizes(self) -> tuple[int, ...]:
        """Number of rows of each tiling: the product of (block size + 1) over its blocks."""
        return tuple(math.prod(self.sizes[k] + 1 for k in tiling) for tiling in self.tilings)

    @cached_property
    def offsets(self) -> tuple[int, ...]:
        """First row of each tiling (tilings are stacked one after another)."""
        return tuple(int(v) for v in np.concatenate(([0], np.cumsum(self.tiling_sizes)[:-1])))

    @property
    def n_rows(self) -> int:
        """Total number of state rows over all tilings."""
        return sum(self.tiling_sizes)

    def rows(self, values: Sequence[int]) -> list[int]:
        """The active row of each tiling for the block values (see :func:`block_values`)."""
        out = []
        for tiling, offset in zip(self.tilings, self.offsets):
            index = 0
            for k in tiling:
                index = index * (self.sizes[k] + 1) + values[k]
            out.append(offset + index)
        return out

    def rows_of_observation(self, observation: np.ndarray) -> list[int]:
        """The active rows of a one-hot observation array."""
        return self.rows(block_values(np.flatnonzero(observation).tolist(), self.sizes))
