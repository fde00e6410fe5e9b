"""t quantiles against a numerical integration of Student's t density; CI by hand."""

import math

import pytest

from formation.sweep.stats import mean_ci, t975


def student_t_cdf(x: float, df: int, n: int = 1000) -> float:
    """0.5 + integral of the t density from 0 to x (composite Simpson, written independently)."""
    log_c = math.lgamma((df + 1) / 2) - math.lgamma(df / 2) - 0.5 * math.log(df * math.pi)

    def pdf(t: float) -> float:
        return math.exp(log_c - (df + 1) / 2 * math.log1p(t * t / df))

    h = x / n
    total = pdf(0.0) + pdf(x) + sum((4 if k % 2 else 2) * pdf(k * h) for k in range(1, n))
    return 0.5 + total * h / 3


def quantile_975(df: int) -> float:
    low, high = 0.0, 20.0
    for _ in range(32):
        mid = (low + high) / 2
        low, high = (mid, high) if student_t_cdf(mid, df) < 0.975 else (low, mid)
    return (low + high) / 2


@pytest.mark.parametrize("df", [1, 2, 3, 4, 7, 12, 29, 30, 31, 45, 80, 200, 1000])
def test_t975_matches_the_integrated_density(df):
    assert t975(df) == pytest.approx(quantile_975(df), abs=6e-4)


def test_t975_decreases_towards_the_normal_quantile():
    values = [t975(df) for df in range(1, 500)]
    assert all(a > b for a, b in zip(values, values[1:]))
    assert values[-1] == pytest.approx(1.96, abs=0.01)
    with pytest.raises(ValueError):
        t975(0)


def test_mean_ci_by_hand():
    # samples 1, 2, 3, 6: mean 3, deviations -2 -1 0 3, s^2 = 14/3, half-width t(3) * s / 2
    ci = mean_ci([1.0, 2.0, None, 3.0, 6.0])
    assert ci.n == 4 and ci.mean == 3.0
    assert ci.half_width == pytest.approx(3.182 * math.sqrt(14 / 3) / 2)
    assert (ci.low, ci.high) == pytest.approx((3.0 - ci.half_width, 3.0 + ci.half_width))


def test_mean_ci_degenerate_cases():
    assert mean_ci([]).n == 0 and math.isnan(mean_ci([None]).mean)
    one = mean_ci([0.5])
    assert one.n == 1 and one.mean == 0.5 and math.isnan(one.half_width)
    same = mean_ci([2.0, 2.0, 2.0])
    assert same.mean == 2.0 and same.half_width == 0.0
