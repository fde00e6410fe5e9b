"""Greedy evaluation and wire files: a hand-made 'always forward' agent on a straight wire."""

import numpy as np
import pytest

from buzzwire.agent import TiledGQAgent
from buzzwire.env import BuzzWireEnv
from buzzwire.evaluate import EpisodeResult, evaluate, load_wire_file, run_episode, summarise
from buzzwire.tiling import FeatureTiler

STRAIGHT = np.column_stack((np.linspace(0.0, 100.0, 1000), np.zeros(1000)))
FORWARD = 16  # 9 * i_w + 3 * i_u + i_theta with i_w = 1 (0), i_u = 2 (+), i_theta = 1 (0): +u


def forward_agent(env, action=FORWARD):
    agent = TiledGQAgent(FeatureTiler.named("joint", env.config.feature_sizes), alpha=0.1, eta=0.0, gamma=0.9, lam=0.0)
    agent.learner.theta.reshape(-1, 27)[:, action] = 1.0  # this action is greedy in every state
    return agent


def test_forward_agent_finishes_a_straight_wire_in_100_steps():
    # x_step 1 along +x: after k steps the loop centre is at x = k; the goal index is the last
    # point (x = 100, the first at distance >= 100), nearest to the centre first at k = 100.
    env = BuzzWireEnv(reward_finish=2000.0)
    result = run_episode(env, forward_agent(env), STRAIGHT)
    assert result == EpisodeResult(length=100, episode_return=2000.0, finished=True, hits=0)


def test_backward_agent_hits_the_start_wall_until_the_step_limit():
    # one step back (-u, action 10) is free, the second hits the wall; prev_pos keeps it there
    env = BuzzWireEnv()
    result = run_episode(env, forward_agent(env, action=10), STRAIGHT, max_steps=50)
    assert result == EpisodeResult(length=50, episode_return=-100.0 * 49, finished=False, hits=49)


def test_evaluate_calls_back_every_step_and_summarise_by_hand():
    env = BuzzWireEnv(reward_finish=2000.0)
    seen = []
    results = evaluate(env, forward_agent(env), [STRAIGHT, STRAIGHT], on_step=lambda k, e, s: seen.append((k, s)))
    assert seen == [(k, s) for k in range(2) for s in range(101)]
    summary = summarise(results + [EpisodeResult(400, -300.0, False, 3)])
    assert summary["episodes"] == 3 and summary["finished"] == 2
    assert summary["finish_rate"] == pytest.approx(2 / 3)
    assert summary["hits"] == 3 and summary["episodes_with_hits"] == 1
    assert summary["mean_return"] == pytest.approx((2000 + 2000 - 300) / 3)
    assert (summary["min_return"], summary["max_return"]) == (-300.0, 2000.0)
    assert summary["mean_length"] == pytest.approx(200.0)
    with pytest.raises(ValueError):
        summarise([])
    # a finish after a hit (hit memory, shield) is finished but not hit-free
    mixed = summarise([EpisodeResult(100, 2000.0, True, 0), EpisodeResult(120, 1900.0, True, 1), EpisodeResult(400, -300.0, False, 3)])
    assert (mixed["finished"], mixed["finished_without_hits"], mixed["episodes_with_hits"]) == (2, 1, 2)


def test_an_episode_from_a_start_pose_begins_there_and_needs_only_the_rest_of_the_wire():
    # from (60, 0.5, 0) the forward agent's centre reaches x = 100 (the goal point) after 40 steps
    env = BuzzWireEnv(reward_finish=2000.0)
    starts = []
    result = run_episode(env, forward_agent(env), STRAIGHT, pose=(60.0, 0.5, 0.0), on_step=lambda e, s: s or starts.append(e.pose))
    assert starts == [(60.0, 0.5, 0.0)]
    assert result == EpisodeResult(length=40, episode_return=2000.0, finished=True, hits=0)
    results = evaluate(env, forward_agent(env), [STRAIGHT, STRAIGHT], poses=[None, (90.0, 0.0, 0.0)])
    assert [r.length for r in results] == [100, 10]  # None: from the wire's start
    with pytest.raises(ValueError, match="2 start poses for 1 wires"):
        evaluate(env, forward_agent(env), [STRAIGHT], poses=[None, None])


def test_load_wire_file_accepts_a_good_wire(tmp_path):
    np.save(tmp_path / "w.npy", STRAIGHT.astype(np.float32))
    wire = load_wire_file(tmp_path / "w.npy")
    assert wire.dtype == np.float64 and np.array_equal(wire, STRAIGHT.astype(np.float32))


@pytest.mark.parametrize(
    "array, message",
    [
        (np.zeros((5, 3)), r"\(n, 2\) array with n >= 2, got shape \(5, 3\)"),
        (np.zeros((1, 2)), r"got shape \(1, 2\)"),
        (np.array([[0.0, 0.0], [1.0, np.nan]]), "finite"),
        (np.array([[1.0, 0.0], [2.0, 0.0]]), r"start at the origin \(0, 0\), its first point is \[1.0, 0.0\]"),
        (np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]]), "consecutive wire points must differ"),
        (np.array([["0", "0"], ["1", "0"]]), "must be numbers"),
    ],
)
def test_load_wire_file_rejects_bad_wires(tmp_path, array, message):
    np.save(tmp_path / "bad.npy", array)
    with pytest.raises(ValueError, match=message):
        load_wire_file(tmp_path / "bad.npy")


def test_load_wire_file_refuses_pickles_and_missing_files(tmp_path):
    np.save(tmp_path / "obj.npy", np.array([None, 1], dtype=object), allow_pickle=True)
    with pytest.raises(ValueError, match="not a readable .npy array"):
        load_wire_file(tmp_path / "obj.npy")
    with pytest.raises(ValueError, match="no such file"):
        load_wire_file(tmp_path / "missing.npy")


def test_hit_memory_agent_hits_once_then_takes_another_action():
    # 'always back' (action 10) again, but the memory row of action 10 makes it the worst action
    # right after it hit: hit, then the next best (forward, 16), then back again (free: one step), ...
    env = BuzzWireEnv()
    agent = TiledGQAgent(
        FeatureTiler.named("joint", env.config.feature_sizes), alpha=0.1, eta=0.0, gamma=0.9, lam=0.0, hit_memory=True
    )
    theta = agent.learner.theta.reshape(-1, 27)
    theta[:1200, 10] = 2.0
    theta[:1200, FORWARD] = 1.0
    theta[1200 + 10, 10] = -5.0  # after a hit with action 10: Q(10) = -3 < Q(16) = 1
    seen = []
    result = run_episode(env, agent, STRAIGHT, max_steps=6, on_step=lambda e, s: seen.append(e.pose[0]))
    # x: start 0; back -> -1; back hits (stays -1); forward -> 0; back -> -1; back hits; forward -> 0
    assert seen == pytest.approx([0.0, -1.0, -1.0, 0.0, -1.0, -1.0, 0.0])
    assert result == EpisodeResult(length=6, episode_return=-200.0, finished=False, hits=2)
