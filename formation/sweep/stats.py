"""Mean and t-based 95 % confidence interval over seeds, without scipy.

The two-sided 95 % interval of a mean of n samples is `mean ± t(0.975, n−1) · s / √n` (s the
sample standard deviation). `t975(df)` reads Student's t quantile from a table for df ≤ 30 and
uses the Cornish–Fisher expansion in 1/df beyond (error < 1e-4 there).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

T975_TABLE = (
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
    2.201, 2.179, 2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086,
    2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
)
"""t(0.975, df) for df = 1 … 30 (standard tables, 3 decimals)."""
Z975 = 1.959963984540054
"""Standard normal 0.975 quantile."""


def t975(df: int) -> float:
    """Student's t 0.975 quantile with `df` >= 1 degrees of freedom."""
    if df < 1:
        raise ValueError(f"degrees of freedom must be >= 1, got {df}")
    if df <= len(T975_TABLE):
        return T975_TABLE[df - 1]
    z = Z975
    g1 = (z**3 + z) / 4
    g2 = (5 * z**5 + 16 * z**3 + 3 * z) / 96
    g3 = (3 * z**7 + 19 * z**5 + 17 * z**3 - 15 * z) / 384
    return z + g1 / df + g2 / df**2 + g3 / df**3


@dataclass(frozen=True)
class MeanCI:
    """Mean of some samples and the half-width of its 95 % t interval."""

    n: int
    """Number of samples (None values excluded)."""
    mean: float
    """Sample mean (nan if n = 0)."""
    half_width: float
    """t(0.975, n−1)·s/√n (nan if n < 2)."""

    @property
    def low(self) -> float:
        return self.mean - self.half_width

    @property
    def high(self) -> float:
        return self.mean + self.half_width


def mean_ci(values: Sequence[float | None]) -> MeanCI:
    """Mean and 95 % t-interval half-width of the non-None `values`."""
    xs = [float(v) for v in values if v is not None]
    n = len(xs)
    if n == 0:
        return MeanCI(0, math.nan, math.nan)
    mean = math.fsum(xs) / n
    if n == 1:
        return MeanCI(1, mean, math.nan)
    s = math.sqrt(math.fsum((x - mean) ** 2 for x in xs) / (n - 1))
    return MeanCI(n, mean, t975(n - 1) * s / math.sqrt(n))
