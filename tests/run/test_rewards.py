import numpy as np
import pytest

from formation.rewards import follower_reward

WEIGHTS = dict(w_cell=1.0, w_distance=2.0, w_angle=0.5, w_lost=5.0, w_collision=3.0, distance_range=0.06, angle_range=np.pi / 2)


def test_reward_cases_by_hand():
    r = follower_reward(
        np.array([0.0, 0.03, -0.5, 0.0, 0.0]),
        np.array([0.0, -np.pi / 4, 0.0, 0.0, 0.0]),
        np.array([True, False, False, True, True]),
        np.array([False, False, False, True, False]),
        np.array([False, False, False, False, True]),
        **WEIGHTS,
    )
    expected = [1.0, -2.0 * 0.5 - 0.5 * 0.5, -2.0, 1.0 - 5.0, 1.0 - 3.0]
    assert r == pytest.approx(expected)


def test_reward_highest_at_zero_error_and_monotone():
    errors = np.linspace(0, 0.06, 7)
    r = follower_reward(errors, 0 * errors, errors == 0, False, False, **WEIGHTS)
    assert r[0] == r.max() and np.all(np.diff(r) < 0)
