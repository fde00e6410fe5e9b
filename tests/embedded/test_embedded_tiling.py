"""Tilings: pinned index rules on hand cases; edges built from the pinned log construction."""

from __future__ import annotations

import math

import pytest

from embedded.tiling import (
    StateGrid,
    action_index,
    feature_index,
    log_edges,
    log_growth,
    log_spec,
    state_index,
    tiling_from_spec,
    uniform_spec,
)


def test_uniform_hand_cases() -> None:
    t = tiling_from_spec(uniform_spec(-1.0, 1.0, 4))  # edges -1, -0.5, 0, 0.5, 1
    assert uniform_spec(-1.0, 1.0, 4)["inner_edges"] == [-0.5, 0.0, 0.5]
    cases = {-5.0: 0, -1.0: 0, -0.75: 0, -0.5: 1, -0.25: 1, 0.0: 2, 0.49: 2, 0.5: 3, 1.0: 3, 9.0: 3}
    assert {x: t.index(x) for x in cases} == cases


def test_log_odd_hand_case() -> None:
    # n=5, w0=1, R=3.5: 0.5 + g + g^2 = 3.5 -> g^2 + g - 3 = 0 -> g = (-1 + sqrt(13)) / 2
    g = (-1 + math.sqrt(13)) / 2
    assert log_growth(5, 3.5, 1.0) == pytest.approx(g, rel=1e-12)
    edges = log_edges(5, 0.0, 3.5, 1.0)
    assert edges == pytest.approx([-(0.5 + g), -0.5, 0.5, 0.5 + g], rel=1e-12)
    t = tiling_from_spec(log_spec(5, 0.0, 3.5, 1.0))
    assert [t.index(x) for x in (-10.0, -2.0, -0.51, -0.5, 0.0, 0.499, 0.5, 1.0, 2.2, 10.0)] == [0, 0, 1, 2, 2, 2, 3, 3, 4, 4]


def test_log_even_hand_case_with_centre() -> None:
    # n=4, w0=1, R=3 around c=10: 1 + g = 3 -> g = 2; edges 10-1, 10, 10+1
    assert log_growth(4, 3.0, 1.0) == pytest.approx(2.0, rel=1e-12)
    assert log_edges(4, 10.0, 3.0, 1.0) == pytest.approx([9.0, 10.0, 11.0])
    t = tiling_from_spec(log_spec(4, 10.0, 3.0, 1.0))
    assert [t.index(x) for x in (0.0, 9.0, 9.99, 10.0, 11.0, 50.0)] == [0, 1, 1, 2, 3, 3]


def test_log_outer_tile_widths_grow_geometrically() -> None:
    n, r, w0 = 9, 0.06, 0.01
    g = log_growth(n, r, w0)
    edges = [-r] + log_edges(n, 0.0, r, w0) + [r]
    widths = [b - a for a, b in zip(edges, edges[1:])]
    assert widths[4] == pytest.approx(w0)
    for j in range(1, 5):
        assert widths[4 + j] == pytest.approx(w0 * g**j, rel=1e-9)
        assert widths[4 - j] == pytest.approx(w0 * g**j, rel=1e-9)


def test_bad_log_parameters() -> None:
    with pytest.raises(ValueError):
        log_growth(2, 1.0, 0.1)
    with pytest.raises(ValueError):
        log_growth(5, 0.2, 0.1)  # 5 tiles of width >= 0.1 need R > 0.25
    with pytest.raises(ValueError):
        tiling_from_spec({"kind": "hexagonal", "n": 3, "inner_edges": [0, 1]})
    with pytest.raises(ValueError):
        tiling_from_spec(uniform_spec(0.0, 1.0, 2)).index(math.nan)


def test_index_arithmetic_and_grid() -> None:
    assert state_index(2, 3, 9) == 21
    assert action_index(1, 2, 3) == 5
    assert feature_index(21, 5, 9) == 194
    grid = StateGrid(tiling_from_spec(log_spec(5, 0.0, 3.5, 1.0)), tiling_from_spec(uniform_spec(-1.0, 1.0, 4)))
    assert grid.n_states == 20
    assert grid.index(0.0, 0.6) == 2 * 4 + 3
    assert grid.unravel(11) == (2, 3)
