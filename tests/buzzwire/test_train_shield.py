"""The shield (a learned safety filter beside Q) and the agent's step memory, by hand."""

import math

import numpy as np
import pytest

from buzzwire.agent import SHIELD_PRIOR, StepMemory, TiledGQAgent
from buzzwire.env import BuzzWireEnv
from buzzwire.evaluate import EpisodeResult, run_episode
from buzzwire.tiling import FeatureTiler

SIZES = (9, 9, 21, 11)
STRAIGHT = np.column_stack((np.linspace(0.0, 100.0, 1000), np.zeros(1000)))
FORWARD, BACK = 16, 10


def make(tiling="singles_joint_pairs", shield=0.2, **kw):
    return TiledGQAgent(FeatureTiler.named(tiling, SIZES), alpha=0.4, eta=0.0, gamma=0.9, lam=0.5,
                        tiling_name=tiling, shield=shield, **kw)


def test_step_memory_keeps_the_hits_from_the_current_pose_only():
    m = StepMemory((0.0, 0.0, 0.0))
    m.update(15, True, (0.0, 0.0, 0.0))       # hit: the pose stays
    m.update(17, True, (0.0, 0.0, 0.0))
    assert m.hit_action == 17 and m.pose_hits == [15, 17]
    m.update(16, False, (1.0, 0.0, 0.0))      # moved
    assert m.hit_action is None and m.pose_hits == []
    m.update(3, True, (0.0, 0.0, 0.0))        # a hit that sent the loop elsewhere (reset_mode start)
    assert m.hit_action == 3 and m.pose_hits == []
    m.reset((5.0, 5.0, 0.0))
    assert m.hit_action is None and m.pose_hits == [] and m.pose == (5.0, 5.0, 0.0)


def test_shield_counts_in_the_joint_cell_and_leaves_out_risky_actions():
    agent = make(shield=0.2)
    rows = agent.tiler.rows((4, 4, 0, 5))
    cell = (4 * 10 + 4) * 12 + 5                # the d_BD x d_AC x phi grid cell
    for _ in range(10):
        agent.record_outcome(rows, 15, True)    # 10 hits in 10 tries: 10 / 20 = 0.5 > 0.2
        agent.record_outcome(rows, 16, False)
    agent.record_outcome(rows, 17, True)        # 1 hit in 1 try: 1 / 11 < 0.2
    assert agent.shield_tries[cell, 15] == 10 and agent.shield_hits[cell, 15] == 10
    assert agent.hit_probabilities(rows)[15] == pytest.approx(10 / (10 + SHIELD_PRIOR))
    assert agent.hit_probabilities(rows)[17] == pytest.approx(1 / (1 + SHIELD_PRIOR))
    assert agent.shielded_actions(rows) == [15]
    assert agent.shielded_actions(rows, pose_hits=[3, 17]) == [3, 15, 17]
    agent.learner.theta.reshape(-1, 27)[rows, 15] = 10.0  # the best value, but shielded
    q = agent.q_values(rows)
    assert q[15] == -math.inf and agent.greedy_action(rows) != 15
    other = agent.tiler.rows((0, 0, 0, 0))      # another cell: nothing counted, nothing shielded
    assert agent.shielded_actions(other) == [] and agent.q_values(other)[15] > -math.inf


def test_shield_never_leaves_out_every_action():
    agent = make(shield=0.2, excluded_actions=tuple(a for a in range(27) if a not in (15, 16, 17)))
    rows = agent.tiler.rows((4, 4, 0, 5))
    for a, hits in ((15, 9), (16, 3), (17, 5)):
        for k in range(10):
            agent.record_outcome(rows, a, k < hits)
    # 9/20 = 0.45 and 5/20 = 0.25 are above 0.2, 3/20 = 0.15 is not
    assert agent.shielded_actions(rows) == [15, 17]
    for _ in range(10):
        agent.record_outcome(rows, 16, True)     # 13/30 = 0.43: all three above, the safest (17) stays
    assert agent.shielded_actions(rows) == [15, 16]
    assert agent.shielded_actions(rows, pose_hits=[17]) == [15, 17]  # the safest one not yet hit here stays: 16


def test_shield_off_ignores_pose_hits_and_needs_the_joint_tiling():
    plain = make(shield=None)
    rows = plain.tiler.rows((4, 4, 0, 5))
    plain.record_outcome(rows, 15, True)
    assert plain.shield_tries.size == 0 and plain.q_values(rows, pose_hits=[15])[15] == 0.0
    with pytest.raises(ValueError, match="joint tiling"):
        make(tiling="concat", shield=0.2)
    with pytest.raises(ValueError, match="probability"):
        make(shield=1.5)


def test_shield_survives_the_weights_file_and_old_files_load_without_it(tmp_path):
    agent = make(shield=0.1)
    rng = np.random.default_rng(3)
    agent.shield_tries[:] = rng.integers(0, 50, size=agent.shield_tries.shape)
    agent.shield_hits[:] = rng.integers(0, 5, size=agent.shield_hits.shape)
    agent.save(tmp_path / "w.npz")
    loaded, _ = TiledGQAgent.load(tmp_path / "w.npz")
    assert loaded.shield == 0.1
    assert np.array_equal(loaded.shield_tries, agent.shield_tries) and np.array_equal(loaded.shield_hits, agent.shield_hits)
    make(shield=None).save(tmp_path / "off.npz")
    assert TiledGQAgent.load(tmp_path / "off.npz")[0].shield is None
    data = dict(np.load(tmp_path / "off.npz"))
    for key in ("shield", "shield_tries", "shield_hits"):
        del data[key]  # a file written before the keys existed
    np.savez(tmp_path / "old.npz", **data)
    assert TiledGQAgent.load(tmp_path / "old.npz")[0].shield is None


def test_shielded_greedy_agent_moves_on_after_each_hit_from_a_pose():
    # 'always back' (10), then forward (16), then the rest: back is free once, then hits the
    # start wall; the shield leaves it out at that pose, so the loop goes forward, then back ...
    env = BuzzWireEnv()
    agent = TiledGQAgent(FeatureTiler.named("joint", env.config.feature_sizes), alpha=0.1, eta=0.0, gamma=0.9,
                         lam=0.0, shield=0.5)
    theta = agent.learner.theta.reshape(-1, 27)
    theta[:, BACK] = 2.0
    theta[:, FORWARD] = 1.0
    seen = []
    result = run_episode(env, agent, STRAIGHT, max_steps=6, on_step=lambda e, s: seen.append(e.pose[0]))
    assert seen == pytest.approx([0.0, -1.0, -1.0, 0.0, -1.0, -1.0, 0.0])
    assert result == EpisodeResult(length=6, episode_return=-200.0, finished=False, hits=2)
