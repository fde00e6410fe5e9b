"""Tilings: pinned formulas, hand-solved log tilings, hypothesis properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from formation.learners import EdgeTiling, LogTiling, UniformTiling, offset_tiling, solve_log_growth

finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)


@st.composite
def log_tilings(draw: st.DrawFn) -> LogTiling:
    n = draw(st.integers(min_value=3, max_value=15))
    w0 = draw(st.floats(min_value=1e-3, max_value=1.0))
    k = (n - 1) // 2 if n % 2 else n // 2
    minimum = w0 * (k + 0.5 if n % 2 else k)
    half_range = minimum * draw(st.floats(min_value=1.05, max_value=50.0))
    centre = draw(st.floats(min_value=-10.0, max_value=10.0))
    return LogTiling(n, centre, half_range, w0)


@st.composite
def uniform_tilings(draw: st.DrawFn) -> UniformTiling:
    low = draw(st.floats(min_value=-100.0, max_value=100.0))
    span = draw(st.floats(min_value=1e-3, max_value=100.0))
    return UniformTiling(low, low + span, draw(st.integers(min_value=1, max_value=20)))


# -- uniform ----------------------------------------------------------------------------------
def test_uniform_hand_values() -> None:
    tiling = UniformTiling(-1.0, 1.0, 4)  # edges -1, -0.5, 0, 0.5, 1
    assert [tiling.index(x) for x in (-5.0, -1.0, -0.75, -0.5, 0.0, 0.49, 0.5, 1.0, 7.0)] == [
        0, 0, 0, 1, 2, 2, 3, 3, 3,
    ]
    assert tiling.centre(0) == -0.75 and tiling.centre(3) == 0.75
    np.testing.assert_array_equal(tiling.edges, [-1.0, -0.5, 0.0, 0.5, 1.0])
    np.testing.assert_array_equal(tiling.centres, [-0.75, -0.25, 0.25, 0.75])
    assert tiling.index(math.inf) == 3 and tiling.index(-math.inf) == 0


@settings(max_examples=200, deadline=None)
@given(uniform_tilings(), st.lists(finite, min_size=1, max_size=20))
def test_uniform_matches_pinned_formula(tiling: UniformTiling, xs: list[float]) -> None:
    x = np.array(xs)
    pinned = np.clip(np.floor((x - tiling.low) / ((tiling.high - tiling.low) / tiling.n)), 0, tiling.n - 1)
    np.testing.assert_array_equal(tiling.indices(x), pinned)
    assert [tiling.index(v) for v in xs] == pinned.astype(int).tolist()


def test_uniform_rejects_bad_parameters() -> None:
    with pytest.raises(ValueError, match="low < high"):
        UniformTiling(1.0, 1.0, 3)
    with pytest.raises(ValueError, match="n >= 1"):
        UniformTiling(0.0, 1.0, 0)


# -- log: hand-solved cases -------------------------------------------------------------------
@pytest.mark.parametrize(
    ("n", "half_range", "w0", "growth", "edges"),
    [
        # odd n=3, k=1: w0/2 + w0 g = R -> 0.5 + g = 2 -> g = 1.5
        (3, 2.0, 1.0, 1.5, [-2.0, -0.5, 0.5, 2.0]),
        # even n=4, k=2: w0 (1 + g) = R -> 1 + g = 3 -> g = 2
        (4, 3.0, 1.0, 2.0, [-3.0, -1.0, 0.0, 1.0, 3.0]),
        # odd n=5, k=2: 0.5 + g + g^2 = 6.5 -> g^2 + g - 6 = 0 -> g = 2
        (5, 6.5, 1.0, 2.0, [-6.5, -2.5, -0.5, 0.5, 2.5, 6.5]),
    ],
)
def test_log_hand_solved(n: int, half_range: float, w0: float, growth: float, edges: list[float]) -> None:
    tiling = LogTiling(n, 0.0, half_range, w0)
    assert tiling.growth == pytest.approx(growth, rel=1e-12)
    np.testing.assert_allclose(tiling.edges, edges, rtol=0, atol=1e-12)
    shifted = LogTiling(n, 3.0, half_range, w0)
    np.testing.assert_allclose(shifted.edges, np.array(edges) + 3.0, rtol=0, atol=1e-12)


def test_log_full_profile_distance_tiling_satisfies_its_equation() -> None:
    tiling = LogTiling(9, 0.0, 0.06, 0.01)
    g, w0 = tiling.growth, 0.01
    assert w0 / 2 + w0 * (g + g**2 + g**3 + g**4) == pytest.approx(0.06, rel=1e-12)
    widths = np.diff(tiling.edges)
    assert widths[4] == pytest.approx(w0, rel=1e-12)
    np.testing.assert_allclose(widths[5:] / widths[4:-1], g, rtol=1e-9)


def test_log_rejects_parameters_without_growth() -> None:
    with pytest.raises(ValueError, match="half_range >"):
        LogTiling(9, 0.0, 0.045, 0.01)  # exactly 4.5 w0: g = 1
    with pytest.raises(ValueError, match="half_range >"):
        solve_log_growth(4, 0.01, 0.01)  # needs R > 2 w0
    with pytest.raises(ValueError, match="n >= 3"):
        LogTiling(2, 0.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="finest_width"):
        LogTiling(5, 0.0, 1.0, 0.0)


def test_log_clamps_and_rejects_nan() -> None:
    tiling = LogTiling(7, 1.0, 2.0, 0.2)
    assert tiling.index(-1e9) == 0 and tiling.index(1e9) == 6
    assert tiling.index(-math.inf) == 0 and tiling.index(math.inf) == 6
    with pytest.raises(ValueError, match="NaN"):
        tiling.index(math.nan)
    with pytest.raises(ValueError, match="NaN"):
        tiling.indices([0.0, math.nan])
    with pytest.raises(IndexError):
        tiling.centre(7)


# -- log: properties --------------------------------------------------------------------------
@settings(max_examples=200, deadline=None)
@given(log_tilings(), st.lists(finite, min_size=1, max_size=20))
def test_log_index_is_searchsorted_in_range_and_monotone(tiling: LogTiling, xs: list[float]) -> None:
    x = np.sort(np.array(xs))
    reference = np.searchsorted(tiling.edges[1:-1], x, side="right")
    got = tiling.indices(x)
    np.testing.assert_array_equal(got, reference)
    assert [tiling.index(v) for v in x.tolist()] == reference.tolist()
    assert got.min() >= 0 and got.max() <= tiling.n - 1
    assert np.all(np.diff(got) >= 0)


@settings(max_examples=200, deadline=None)
@given(log_tilings(), st.floats(min_value=0.0, max_value=1.0))
def test_log_mirror_symmetric_away_from_edges(tiling: LogTiling, u: float) -> None:
    c, r = tiling.centre_value, tiling.half_range
    x = c - 1.2 * r + u * 2.4 * r
    edges = tiling.edges
    assume(np.min(np.abs(edges - x)) > 1e-9 * max(1.0, abs(c) + r))
    assert tiling.index(2 * c - x) == tiling.n - 1 - tiling.index(x)


@settings(max_examples=200, deadline=None)
@given(log_tilings())
def test_log_tiles_strictly_narrower_towards_centre(tiling: LogTiling) -> None:
    edges = tiling.edges
    widths = np.diff(edges)
    half = tiling.n // 2
    assert np.all(np.diff(widths[half:]) > 0), "right side must grow outward"
    assert np.all(np.diff(widths[: tiling.n - half]) < 0), "left side must shrink towards the centre"
    assert edges[0] == tiling.centre_value - tiling.half_range
    assert edges[-1] == tiling.centre_value + tiling.half_range
    np.testing.assert_allclose(widths, widths[::-1], rtol=1e-9)


@settings(max_examples=100, deadline=None)
@given(st.one_of(log_tilings(), uniform_tilings()))
def test_centres_inside_their_tiles(tiling: LogTiling | UniformTiling) -> None:
    edges = tiling.edges
    for i in range(tiling.n):
        centre = tiling.centre(i)
        assert edges[i] < centre < edges[i + 1]
        assert tiling.index(centre) == i
    np.testing.assert_allclose(tiling.centres, [tiling.centre(i) for i in range(tiling.n)])


# -- explicit edges and offsets ---------------------------------------------------------------
def test_edge_tiling_and_offset() -> None:
    base = UniformTiling(0.0, 4.0, 4)
    shifted = offset_tiling(base, 0.25)
    np.testing.assert_allclose(shifted.edges, [0.0, 1.25, 2.25, 3.25, 4.0])
    assert [shifted.index(x) for x in (1.2, 1.25, 3.3)] == [0, 1, 3]
    log = LogTiling(5, 0.0, 6.5, 1.0)  # edges -6.5 -2.5 -0.5 0.5 2.5 6.5
    np.testing.assert_allclose(offset_tiling(log, 0.5).edges, [-6.5, -1.5, 0.0, 1.5, 4.5, 6.5])
    np.testing.assert_array_equal(offset_tiling(log, 0.0).edges, log.edges)
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        offset_tiling(base, 1.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        EdgeTiling((0.0, 1.0, 1.0))
    assert EdgeTiling((0.0, 1.0, 3.0)).widths.tolist() == [1.0, 2.0]
