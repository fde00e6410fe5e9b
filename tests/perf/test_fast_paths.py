"""Every fast path equals its plain counterpart exactly (issue 7): scan's wall culling, the
agents' act_index/learn_index, env.step_arrays, and the Trainer's fast loop."""

import math

import numpy as np
import pytest

from formation.env import FormationEnv
from formation.learners import AgentConfig, GQAgent
from formation.physics.world import World
from formation.run import Trainer
from formation.scenario import Scenario
from formation.sensors import proximity
from formation.sensors.proximity import APERTURE_RAD, BODY_RADIUS_M, IR_BEARINGS_RAD, RANGE_M, scan

SMALL = Scenario().with_overrides({
    "followers.count": 3, "run.steps": 10**6, "run.log_interval": 100, "run.checkpoint_interval": 0,
    "run.window": 500, "run.stabilisation_window": 200, "run.record_interval": 0,
})


def _plain_scan(poses, walls, wall_radius=0.0):
    return proximity._scan(poses, walls, BODY_RADIUS_M, IR_BEARINGS_RAD, RANGE_M, APERTURE_RAD, wall_radius, False)


def _random_poses(rng, n, half):
    return np.column_stack([rng.uniform(-half, half, n), rng.uniform(-half, half, n), rng.uniform(-math.pi, math.pi, n)])


def test_wall_culling_is_bit_identical_to_the_full_scan():
    walls = World(1).walls
    rng = np.random.default_rng(7)
    culled_some = seen_walls = 0
    for trial in range(300):
        # robots anywhere in the arena, some hugging a wall, a few inside the culling margin's reach
        poses = _random_poses(rng, int(rng.integers(1, 9)), 0.8 - BODY_RADIUS_M)
        fast, plain = scan(poses, walls), _plain_scan(poses, walls)
        assert np.array_equal(fast, plain, equal_nan=True)
        near = proximity._near_walls(poses, proximity._wall_boxes(walls.tobytes(), BODY_RADIUS_M + RANGE_M + 1e-9))
        culled_some += near is not None
        seen_walls += bool(np.isfinite(plain).any())
    assert culled_some > 50 and seen_walls > 50  # both branches were exercised


def test_wall_culling_with_slanted_walls_and_a_robot_just_inside_reach():
    walls = np.array([[0.0, 0.0, 0.3, 0.2], [-0.5, 0.4, -0.1, 0.9]])
    rng = np.random.default_rng(3)
    for _ in range(200):
        poses = _random_poses(rng, 4, 0.6)
        assert np.array_equal(scan(poses, walls), _plain_scan(poses, walls))
    # ps0 looking straight at a wall from just inside the range (centre r + range - 1 um away)
    pose = np.array([[0.15 + BODY_RADIUS_M + RANGE_M - 1e-6, 0.1, math.pi - IR_BEARINGS_RAD[0]]])
    wall = np.array([[0.15, -0.5, 0.15, 0.5]])
    assert scan(pose, wall)[0, 0] == pytest.approx(RANGE_M - 1e-6, abs=1e-12)
    assert np.array_equal(scan(pose, wall), _plain_scan(pose, wall))


def test_capsule_walls_keep_the_full_path():
    walls = World(1).walls
    poses = _random_poses(np.random.default_rng(1), 5, 0.7)
    assert np.array_equal(scan(poses, walls, wall_radius=0.01), _plain_scan(poses, walls, wall_radius=0.01))


@pytest.mark.parametrize("config", [AgentConfig(epsilon=0.3), AgentConfig(epsilon=0.2, target_epsilon=0.1, eta=0.5)])
def test_act_index_and_learn_index_equal_act_and_learn(config):
    plain, fast = GQAgent("embedded", config), GQAgent("embedded", config)
    rng_plain, rng_fast, world = np.random.default_rng(5), np.random.default_rng(5), np.random.default_rng(9)
    n_states = plain.n_states
    s = 12
    for step in range(3000):
        a = plain.act(s, rng_plain)
        b = fast.act_index(s, rng_fast)
        assert a == b
        reward = float(world.normal())
        terminal = bool(world.random() < 0.05)
        s_next = int(world.integers(n_states)) if step % 3 else s  # revisits make ties and traces
        d_plain = plain.learn(s, a, reward, s_next, terminal=terminal)
        d_fast = fast.learn_index(s, b, reward, s_next, terminal)
        assert d_plain == d_fast
        s = s_next
    assert np.array_equal(plain.learner.theta, fast.learner.theta)
    assert np.array_equal(plain.learner.w, fast.learner.w)
    assert np.array_equal(plain.learner.traces(), fast.learner.traces())
    assert rng_plain.random() == rng_fast.random()


def test_step_arrays_is_step_without_the_dicts():
    by_dict, by_array = FormationEnv(SMALL), FormationEnv(SMALL)
    by_dict.reset(seed=4)
    by_array.reset(seed=4)
    rng = np.random.default_rng(0)
    for step in range(300):
        actions = rng.uniform(-1.3, 1.3, (3, 2))
        given = {agent: actions[i].astype(np.float32) for i, agent in enumerate(by_dict.possible_agents) if (step + i) % 7}
        arrays = np.array([given.get(agent, np.zeros(2)) for agent in by_dict.possible_agents], dtype=np.float64)
        _, rewards, _, _, infos = by_dict.step(given)
        by_array.step_arrays(arrays)
        assert np.array_equal(by_dict.poses, by_array.poses)
        assert np.array_equal(by_dict.readings, by_array.readings)
        assert np.array_equal(by_dict.reward, by_array.reward)
        assert by_dict.state_index == by_array.state_index
        assert [rewards[a] for a in by_dict.possible_agents] == by_array.reward.tolist()
        assert [infos[a]["episode_end"] for a in by_dict.possible_agents] == by_array.episode_end.tolist()


def test_state_indices_are_the_coder_of_the_state():
    env = FormationEnv(SMALL)
    env.reset(seed=1)
    coder = env.profile.state_coder()
    for _ in range(200):
        env.step_arrays(np.full((3, 2), 0.4))
        assert env.state_index == coder.indices(env.state).tolist()
        assert env.true_index == coder.indices(env.true_errors).tolist()


def test_fast_training_loop_equals_the_pettingzoo_loop(tmp_path):
    runs = {}
    for fast in (True, False):
        trainer = Trainer(SMALL, tmp_path / str(fast), record=False)
        trainer.start()
        trainer.train(1500, progress=False, fast=fast, finish=False)
        runs[fast] = trainer
    a, b = runs[True], runs[False]
    for agent in a.agents:
        assert np.array_equal(a.agents[agent].learner.theta, b.agents[agent].learner.theta)
        assert np.array_equal(a.agents[agent].learner.w, b.agents[agent].learner.w)
    assert np.array_equal(a.env.poses, b.env.poses)
    assert a.rng.random() == b.rng.random()
    sa, sb = a.metrics.summary(wall_time_s=1.0), b.metrics.summary(wall_time_s=1.0)
    assert sa == sb
    assert any(f["losses"] or f["collisions"] for f in sa["followers"].values())  # episode ends were exercised
