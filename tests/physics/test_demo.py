import math

import numpy as np
import pytest

from formation.demo import (
    FOLLOW_DISTANCE_M,
    distance_and_bearing,
    print_world_demo,
    proportional_follow,
    run_world_demo,
)


def test_distance_and_bearing_by_hand():
    d, b = distance_and_bearing(np.array([0.0, 0.0, math.pi / 2]), np.array([-0.1, 0.1, 0.0]))
    assert d == pytest.approx(math.hypot(0.1, 0.1)) and b == pytest.approx(math.pi / 4)


def test_proportional_follow_turns_toward_and_closes_the_gap():
    left, right = proportional_follow(np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.05, 0.0]))
    assert right > left > 0
    left, right = proportional_follow(np.array([0.0, 0.0, 0.0]), np.array([FOLLOW_DISTANCE_M, 0.0, 0.0]))
    assert left == right == 0.0


def test_world_demo_summary(capsys):
    summary = run_world_demo(n_followers=2, steps=600, seed=3)
    assert summary["steps"] == 600 and summary["simulated_s"] == pytest.approx(30.0)
    assert 0.2 < summary["laps"] < 1.0
    assert summary["leader_max_offset_m"] < 0.03
    assert [f["name"] for f in summary["followers"]] == ["follower_1", "follower_2"]
    for follower in summary["followers"]:
        assert abs(follower["mean_distance_error_m"]) < 0.05 and follower["mean_abs_bearing_rad"] < 0.3
    assert summary["min_distance_m"] > summary["body_diameter_m"]
    print_world_demo(summary)
    out = capsys.readouterr().out
    assert "hand-written proportional follow controller" in out and "follower_2" in out


def test_world_demo_is_deterministic_per_seed():
    first = run_world_demo(n_followers=2, steps=300, seed=5)
    assert first == run_world_demo(n_followers=2, steps=300, seed=5)
    assert first["laps"] != run_world_demo(n_followers=2, steps=300, seed=6)["laps"]
