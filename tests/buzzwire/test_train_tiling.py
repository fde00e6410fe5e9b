"""The feature tiler: block values from one-hot bits (incl. the all-zero 'no crossing' block) and rows."""

import math

import numpy as np
import pytest

from buzzwire.env import BuzzWireEnv
from buzzwire.features import angle_bin, circle_bin, line_bin
from buzzwire.tiling import TILINGS, FeatureTiler, block_values

SIZES = (9, 9, 21, 11)


def test_block_values_one_bit_per_block():
    # bits: d_BD 4 -> 4; d_AC 9 + 2 -> 2; theta 18 + 10 -> 10; phi 39 + 5 -> 5
    assert block_values([4, 11, 28, 44], SIZES) == (4, 2, 10, 5)


def test_all_zero_block_gets_its_own_value():
    # no back-edge crossing (d_AC block empty): its value is its size, 9
    assert block_values([4, 28, 44], SIZES) == (4, 9, 10, 5)
    # both edge blocks empty, bits given in any order
    assert block_values([44, 18], SIZES) == (9, 9, 0, 5)
    assert block_values([], SIZES) == SIZES


def test_block_values_rejects_two_bits_in_a_block_and_out_of_range_bits():
    with pytest.raises(ValueError, match="more than one bit"):
        block_values([1, 2], SIZES)
    with pytest.raises(ValueError, match="outside"):
        block_values([50], SIZES)


def test_joint_rows_by_hand():
    tiler = FeatureTiler.named("joint", SIZES)  # d_BD x d_AC x phi, each + 'none'
    assert tiler.tiling_sizes == (10 * 10 * 12,)
    assert tiler.rows((4, 2, 10, 5)) == [(4 * 10 + 2) * 12 + 5]
    assert tiler.rows((9, 9, 0, 11)) == [tiler.n_rows - 1]  # the last row: both 'none', phi 'none'
    assert tiler.rows((0, 0, 20, 0)) == [0]  # theta is ignored


def test_concat_rows_are_one_per_block_with_offsets():
    tiler = FeatureTiler.named("concat", SIZES)
    assert tiler.tiling_sizes == (10, 10, 22, 12)
    assert tiler.offsets == (0, 10, 20, 42)
    assert tiler.rows((4, 9, 10, 5)) == [4, 10 + 9, 20 + 10, 42 + 5]


def test_joint_pairs_rows_cover_distinct_ranges():
    tiler = FeatureTiler.named("joint_pairs", SIZES)
    assert tiler.tiling_sizes == (1200, 100, 120, 120)
    rows = tiler.rows((4, 2, 10, 5))
    assert rows == [(4 * 10 + 2) * 12 + 5, 1200 + 42, 1300 + 4 * 12 + 5, 1420 + 2 * 12 + 5]


def test_stacked_tilings_are_concat_then_the_grids():
    values = (4, 2, 10, 5)
    concat = [4, 10 + 2, 20 + 10, 42 + 5]  # the four block rows of test_concat_rows_are_one_per_block_with_offsets
    grids = FeatureTiler.named("joint_pairs", SIZES).rows(values)
    stacked = FeatureTiler.named("concat_joint_pairs", SIZES)
    assert stacked.tiling_sizes == (10, 10, 22, 12, 1200, 100, 120, 120) and stacked.n_rows == 54 + 1540
    assert stacked.rows(values) == [*concat, *(54 + r for r in grids)]
    singles = FeatureTiler.named("singles_joint_pairs", SIZES)  # no theta: d_BD, d_AC, phi rows, then the grids
    assert singles.tiling_sizes == (10, 10, 12, 1200, 100, 120, 120)
    assert singles.rows(values) == [4, 10 + 2, 20 + 5, *(32 + r for r in grids)]
    assert singles.rows((4, 2, 0, 5)) == singles.rows(values)  # theta is ignored


def test_every_named_tiling_maps_all_values_into_distinct_rows():
    small = (2, 2, 3, 2)
    for name in TILINGS:
        tiler = FeatureTiler.named(name, small)
        seen = {}
        for values in np.ndindex(*(s + 1 for s in small)):
            for t, row in enumerate(tiler.rows(values)):
                assert tiler.offsets[t] <= row < tiler.offsets[t] + tiler.tiling_sizes[t]
                key = tuple(values[k] for k in tiler.tilings[t])
                assert seen.setdefault((t, row), key) == key  # one row <-> one joint value
        assert len(seen) == tiler.n_rows


def test_bad_tilings_are_rejected():
    with pytest.raises(ValueError, match="unknown tiling"):
        FeatureTiler.named("nope", SIZES)
    with pytest.raises(ValueError, match="distinct"):
        FeatureTiler(SIZES, ((0, 0),))
    with pytest.raises(ValueError, match="outside"):
        FeatureTiler(SIZES, ((4,),))
    with pytest.raises(ValueError, match="at least one"):
        FeatureTiler(SIZES, ())


def test_rows_of_env_observations_match_the_raw_features():
    env = BuzzWireEnv(theta_step=math.pi / 18, amp_max=20.0)
    tiler = FeatureTiler.named("joint_theta", env.config.feature_sizes)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    seen_none = False
    for _ in range(200):
        f = env.features
        d_bd = 9 if f.d_bd is None else line_bin(f.d_bd, 10.0, 9)
        d_ac = 9 if f.d_ac is None else line_bin(f.d_ac, 10.0, 9)
        seen_none |= f.d_ac is None
        expected = ((d_bd * 10 + d_ac) * 22 + circle_bin(f.theta, 21)) * 12 + angle_bin(f.phi, 11)
        assert tiler.rows_of_observation(obs) == [expected]
        obs, *_ = env.step(int(rng.choice([16, 16, 16, int(rng.integers(27))])))
    assert seen_none  # the start has no back-edge crossing
