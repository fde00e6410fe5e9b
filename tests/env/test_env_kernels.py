"""The env's compiled bookkeeping (`formation.env_kernels`, `rewards.reward_of`, the world's pose
read-out, the metrics' heading jerk) against the numpy code each replaced."""

import math

import numpy as np
import pytest

from formation import jit
from formation.env_kernels import follower_states_into, grid_index, step_outcome_into
from formation.learners.profiles import PROFILES
from formation.metrics import _heading_step
from formation.physics.kinematics import wrap_angle
from formation.physics.world import World
from formation.rewards import follower_reward, reward_of

WEIGHTS = dict(w_cell=1.0, w_distance=0.5, w_angle=0.3, w_lost=2.0, w_collision=1.5, distance_range=0.08, angle_range=1.0)


def _grid():
    coder = PROFILES["full"].state_coder()
    return coder, coder.first.edges[1:-1].copy(), coder.second.edges[1:-1].copy(), coder.second.n


def _numpy_states(truth, estimates, last_angle, optimal, reach, fov, band, distance_range, absolute, coder):
    """The numpy form of `FormationEnv._sense` after the estimator (before the kernels)."""
    lost_ir = estimates[:, 2] != 0.0
    distance = truth[:, 0] + optimal
    lost = (distance > reach) | (np.abs(truth[:, 1]) > fov)
    true_index = coder.indices(truth)
    if absolute:
        state, state_index = truth.copy(), true_index
    else:
        state = estimates[:, :2].copy()
        last_angle = np.where(lost_ir, last_angle, estimates[:, 1])
        state[lost_ir, 0] = distance_range
        state[lost_ir, 1] = last_angle[lost_ir]
        state_index = coder.indices(state)
    in_band = (distance >= band[0]) & (distance <= band[1])
    return state, state_index, true_index, lost, ~lost_ir, in_band, last_angle


@pytest.mark.parametrize("absolute", [False, True])
def test_follower_states_equal_the_numpy_form(absolute):
    coder, inner0, inner1, n1 = _grid()
    rng = np.random.default_rng(1)
    last = rng.uniform(-1, 1, 6)
    for _ in range(300):
        truth = np.column_stack([rng.uniform(-0.15, 0.2, 6), rng.uniform(-2.5, 2.5, 6)])
        estimates = np.column_stack([rng.uniform(-0.1, 0.1, 6), rng.uniform(-1, 1, 6), rng.random(6) < 0.3]).astype(float)
        want = _numpy_states(truth, estimates, last, 0.13, 0.224, 2.18, (0.09, 0.17), 0.2, absolute, coder)
        state, idx, true_idx = np.empty((6, 2)), np.empty(6, np.int64), np.empty(6, np.int64)
        lost, sensed, in_band = np.empty(6, bool), np.empty(6, bool), np.empty(6, bool)
        got_last = last.copy()
        assert follower_states_into(truth, estimates, got_last, 0.13, 0.224, 2.18, 0.09, 0.17, 0.2, absolute,
                                    inner0, inner1, n1, state, idx, true_idx, lost, sensed, in_band)
        for got, expected in zip((state, idx, true_idx, lost, sensed, in_band), want):
            assert np.array_equal(got, expected)
        if not absolute:
            assert np.array_equal(got_last, want[-1])
            last = got_last


def test_grid_index_is_the_coder_index_and_flags_nan():
    coder, inner0, inner1, n1 = _grid()
    rng = np.random.default_rng(2)
    edges = np.concatenate([coder.first.edges, rng.uniform(-0.2, 0.2, 200)])  # tile edges exactly, too
    for x0, x1 in zip(edges, np.resize(np.concatenate([coder.second.edges, rng.uniform(-3, 3, 200)]), edges.size)):
        assert grid_index(inner0, inner1, n1, x0, x1) == coder.index(x0, x1)
    assert grid_index(inner0, inner1, n1, math.nan, 0.0) == -1


def test_reward_of_is_follower_reward():
    rng = np.random.default_rng(3)
    d, a = rng.uniform(-0.2, 0.2, 500), rng.uniform(-3, 3, 500)
    cell, lost, hit = rng.random(500) < 0.3, rng.random(500) < 0.2, rng.random(500) < 0.2
    want = follower_reward(d, a, cell, lost, hit, **WEIGHTS)
    got = [reward_of(*args, *WEIGHTS.values()) for args in zip(d, a, cell, lost, hit)]
    assert np.array_equal(np.array(got), want)


def test_step_outcome_counts_lost_steps_and_pays_the_reward():
    rng = np.random.default_rng(4)
    unseen = np.zeros(4, np.int64)
    reference = np.zeros(4, np.int64)
    for _ in range(200):
        lost, collided = rng.random(4) < 0.6, rng.random(4) < 0.1
        truth = np.column_stack([rng.uniform(-0.1, 0.1, 4), rng.uniform(-1, 1, 4)])
        true_index = rng.integers(0, 3, 4)
        declared, end, reward = np.empty(4, bool), np.empty(4, bool), np.empty(4)
        any_end = step_outcome_into(lost, unseen, 3, collided, truth, true_index, 1, *WEIGHTS.values(), declared, end, reward)
        reference += 1
        reference[~lost] = 0
        assert np.array_equal(unseen, reference)
        assert np.array_equal(declared, reference >= 3)
        assert np.array_equal(end, declared | collided) and any_end == end.any()
        assert np.array_equal(reward, follower_reward(truth[:, 0], truth[:, 1], true_index == 1, declared, collided, **WEIGHTS))


def test_world_poses_wrap_headings_like_wrap_angle():
    world = World(4)
    rng = np.random.default_rng(5)
    for _ in range(150):  # spinning robots: headings run through many turns
        world.set_wheel_speeds(rng.uniform(-0.13, 0.13, (4, 2)) * [1, -1])
        world.step()
        rows = world._state[world._robot_rows]
        poses = world.poses()
        assert np.array_equal(poses[:, 2], wrap_angle(rows[:, world._angle_col]))
        assert np.array_equal(poses[:, :2], rows[:, world._pos_col:world._pos_col + 2])


def test_heading_step_is_the_wrapped_turn_difference():
    rng = np.random.default_rng(6)
    headings = rng.uniform(-math.pi, math.pi, (50, 3))
    last, turn, jerk = headings[0].copy(), np.empty(3), np.zeros(3)
    want, last_turn = np.zeros(3), None
    for i in range(1, 50):
        _heading_step(headings[i], last, turn, jerk, i == 1)
        expected = np.angle(np.exp(1j * (headings[i] - headings[i - 1])))
        if last_turn is not None:
            want += np.abs(expected - last_turn)
        last_turn = expected
        np.testing.assert_allclose(turn, expected, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(jerk, want, rtol=0.0, atol=1e-10)
    assert np.array_equal(last, headings[-1])


@pytest.mark.skipif(not jit.ENABLED, reason="numba not installed: the kernels are the interpreted ones")
def test_compiled_step_outcome_equals_the_interpreted_one():
    rng = np.random.default_rng(7)
    args = (rng.random(5) < 0.5, np.array([0, 1, 2, 3, 4]), 3, rng.random(5) < 0.2,
            rng.uniform(-0.1, 0.1, (5, 2)), rng.integers(0, 3, 5), 1, *WEIGHTS.values())
    outs = [(np.empty(5, bool), np.empty(5, bool), np.empty(5)) for _ in range(2)]
    unseen = [args[1].copy(), args[1].copy()]
    a = step_outcome_into(args[0], unseen[0], *args[2:], *outs[0])
    b = jit.interpreted(step_outcome_into)(args[0], unseen[1], *args[2:], *outs[1])
    assert a == b and np.array_equal(unseen[0], unseen[1])
    for x, y in zip(*outs):
        assert np.array_equal(x, y)
