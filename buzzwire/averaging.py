"""Iterate (Polyak-Ruppert) averaging of the GQ(lambda) weights, for evaluation only.

The greedy policy of the last weights oscillates strongly from one validation point to the
next (docs/buzzwire-training.md); the average of the recent iterates is a much steadier policy.
The average never feeds back into learning: training updates the raw theta as before, and the
trainer evaluates (and saves) the average.

From training step ``start`` on (the iterate after the update of step ``start`` is the first),
with n the number of iterates averaged so far:

    theta_bar_1 = theta_start
    theta_bar_n = theta_bar_(n-1) + (theta_n - theta_bar_(n-1)) / min(n, horizon)

``horizon=None`` is the uniform mean of all iterates since ``start``; a finite ``horizon`` N is
the uniform mean for the first N iterates, then an exponential average with weight 1/N
(time constant N steps).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


class IterateAverage:
    """Running (uniform or exponential) average of weight vectors from a start step on."""

    def __init__(self, start: int, horizon: int | None = None) -> None:
        if start < 0:
            raise ValueError(f"start must be >= 0, got {start}")
        if horizon is not None and horizon < 1:
            raise ValueError(f"horizon must be >= 1 or None, got {horizon}")
        self.start = start
        """First training step whose iterate is averaged."""
        self.horizon = horizon
        """None: uniform mean; N: weight 1/min(n, N)."""
        self.count = 0
        """Number of iterates averaged so far."""
        self.value: NDArray[np.float64] | None = None
        """The average (None before ``start``)."""
        self._delta: NDArray[np.float64] | None = None

    def update(self, step: int, theta: NDArray[np.float64]) -> None:
        """Fold in the weights after the update of training step ``step`` (ignored before ``start``)."""
        if step < self.start:
            return
        self.count += 1
        if self.value is None:
            self.value = np.array(theta, dtype=np.float64)
            self._delta = np.empty_like(self.value)
            return
        assert self._delta is not None
        n = self.count if self.horizon is None else min(self.count, self.horizon)
        np.subtract(theta, self.value, out=self._delta)
        self._delta /= n
        self.value += self._delta
