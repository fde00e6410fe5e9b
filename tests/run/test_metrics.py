"""Metrics on hand-made step streams, checked against direct counting."""

import numpy as np
import pytest

from formation.metrics import MetricsTracker, block_mask, histogram_shares, stabilisation_step


def test_block_mask_is_the_3x3_around_the_centre():
    mask = block_mask(9, 9)
    assert mask.sum() == 9 and mask[3:6, 3:6].all()
    assert block_mask(5, 5)[1:4, 1:4].all() and block_mask(5, 5).sum() == 9


def test_histogram_shares_by_hand():
    visits = np.zeros((9, 9), int)
    visits[4, 4], visits[4, 5], visits[0, 0] = 6, 3, 1
    shares = histogram_shares(visits)
    assert shares["share_optimal_cell"] == 0.6
    assert shares["share_3x3"] == 0.9
    assert shares["most_visited_cell"] == [4, 4] and shares["most_visited_share"] == 0.6
    assert histogram_shares(np.zeros((5, 5)))["most_visited_cell"] is None


@pytest.mark.parametrize(
    ("shares", "expected"),
    [([0.5, 0.96, 0.97], 20), ([0.96, 0.97, 0.99], 10), ([0.96, 0.5, 0.99], 30), ([0.99, 0.94], None), ([], None)],
)
def test_stabilisation_step(shares, expected):
    steps = np.arange(1, len(shares) + 1) * 10
    assert stabilisation_step(steps, np.array(shares)) == expected


def test_tracker_counts_match_direct_counting():
    rng = np.random.default_rng(3)
    steps, n = 1000, 81
    states = rng.integers(0, n, size=(steps, 2))
    states[600:, 0] = 40  # follower_1 settles into the optimal cell at step 600
    tracker = MetricsTracker(["follower_1", "follower_2"], 9, 9, chunk=50, window=200, stabilisation_window=100)
    for t in range(steps):
        tracker.record(states[t], states[t], [True, t % 2 == 0], [1.0, -1.0], [0.01, 0.02], [0.1, 0.2],
                       [t == 10, False], [False, t == 20], np.array([0.01 * t, 0.0, 0.0]))
    summary = tracker.summary(wall_time_s=2.0)
    assert summary["steps"] == steps and summary["steps_per_second"] == 500.0
    f1, f2 = summary["followers"]["follower_1"], summary["followers"]["follower_2"]
    direct = np.bincount(states[:, 1], minlength=n).reshape(9, 9)
    assert np.array_equal(np.array(f2["all"]["visits"]), direct)
    mask = block_mask(9, 9).ravel()
    assert f2["all"]["share_3x3"] == pytest.approx(mask[states[:, 1]].mean())
    assert f2["window"]["share_3x3"] == pytest.approx(mask[states[-200:, 1]].mean())
    assert f1["window"]["share_optimal_cell"] == 1.0 and f1["window"]["steps"] == 200
    assert f1["stabilisation_step"] == 700  # first 100-step window fully after step 600
    assert f2["all"]["time_in_band"] == 0.5 and f1["all"]["mean_reward"] == 1.0
    assert (f1["losses"], f1["collisions"], f2["losses"], f2["collisions"]) == (1, 0, 0, 1)
    # leader turns at a constant rate: zero jerk; followers never turn
    assert summary["leader_smoothness"] == pytest.approx(0.0, abs=1e-12) and f1["smoothness"] == 0.0
    assert len(tracker.samples["steps"]) == steps // 50


def test_tracker_state_round_trip_continues_identically():
    rng = np.random.default_rng(5)
    rows = [(rng.integers(0, 81, 2), rng.random(2) < 0.5, rng.random(2), rng.random(3)) for _ in range(300)]

    def feed(tracker, part):
        for s, band, r, h in part:
            tracker.record(s, s, band, r, r, r, band, ~band, h)

    make = lambda: MetricsTracker(["a", "b"], 9, 9, chunk=50, window=100, stabilisation_window=50)
    straight = make()
    feed(straight, rows)
    first = make()
    feed(first, rows[:150])
    scalars, arrays = first.get_state()
    second = make()
    second.set_state(scalars, arrays)
    feed(second, rows[150:])
    assert second.summary(wall_time_s=1.0) == straight.summary(wall_time_s=1.0)


def test_first_reach_step():
    from formation.metrics import first_reach_step

    steps = np.array([10, 20, 30, 40])
    assert first_reach_step(steps, np.array([0.5, 0.96, 0.2, 0.99])) == 20
    assert first_reach_step(steps, np.array([0.5, 0.6, 0.2, 0.9])) is None
