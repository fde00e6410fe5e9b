"""Exploring starts (run.exploring_starts): where a training episode may begin, and the loop that uses them."""

import math

import numpy as np
import pytest

from buzzwire.env import BuzzWireEnv
from buzzwire.scenario import Scenario
from buzzwire.starts import ATTEMPTS, draw_pose, exploring_reset, start_poses
from buzzwire.train import TrainingLog, make_agent, make_env, train_steps


def corner_wire():
    """East 30 then north 30, points 0.1 apart: the local heading is 0 before the corner, pi/2 after."""
    east = np.column_stack([np.linspace(0.0, 30.0, 301), np.zeros(301)])
    north = np.column_stack([np.full(300, 30.0), np.linspace(0.1, 30.0, 300)])
    return np.vstack([east, north])


def test_draw_pose_without_spread_sits_on_a_wire_point_before_the_goal_along_the_wire():
    wire = corner_wire()
    rng = np.random.default_rng(1)
    for _ in range(200):
        x, y, theta = draw_pose(wire, 450, rng, lateral=0.0, heading=0.0)
        j = int(np.flatnonzero((wire[:, 0] == x) & (wire[:, 1] == y))[0])
        assert j < 450
        assert theta == pytest.approx(0.0 if j < 300 else math.pi / 2, abs=1e-12)


def test_draw_pose_spreads_sideways_and_in_heading_within_the_bounds():
    wire = corner_wire()
    rng = np.random.default_rng(2)
    shifts, turns = [], []
    for _ in range(500):
        x, y, theta = draw_pose(wire, 250, rng, lateral=2.0, heading=0.3)  # the east leg only
        shifts.append(y)  # sideways = along y on the east leg, x stays on a wire point
        turns.append(theta)
        assert 0.0 <= x < 25.0 and np.isclose(x * 10.0, round(x * 10.0))
    assert max(np.abs(shifts)) <= 2.0 and max(np.abs(turns)) <= 0.3
    assert min(shifts) < -1.5 and max(shifts) > 1.5 and min(turns) < -0.2 and max(turns) > 0.2  # both ways


def test_exploring_reset_restarts_the_same_wire_at_a_pose_that_does_not_hit():
    env = BuzzWireEnv(amp_max=20.0, seed=None)
    env.reset(seed=5)
    wire = env.wire.copy()
    obs, info = exploring_reset(env, np.random.default_rng(3), lateral=2.0, heading=0.3)
    assert np.array_equal(env.wire, wire)
    assert info["loop_pose"] == env.pose and not env.hits_at(env.pose)
    assert np.hypot(*env.pose[:2]) > 0.5  # not the origin start
    assert obs.shape == env.observation_space.shape


class AcrossTheWire:
    """A stand-in generator whose draws all turn the loop across the wire (every pose hits)."""

    def __init__(self):
        self.draws = 0

    def integers(self, low, high):
        return 100

    def uniform(self, low, high):
        self.draws += 1
        return high  # lateral 0 ... and heading +pi/2: the wire runs along the loop's long axis


def test_exploring_reset_gives_up_after_the_attempts_and_leaves_the_env_alone():
    env = BuzzWireEnv(wire_set="corner")
    env.reset(options={"wire": corner_wire()})
    before = env.pose
    stub = AcrossTheWire()
    assert exploring_reset(env, stub, lateral=0.0, heading=math.pi / 2) is None
    assert stub.draws == 2 * ATTEMPTS and env.pose == before


def test_start_poses_draw_one_free_pose_per_wire_near_its_goal_and_none_when_all_hit():
    env = BuzzWireEnv(wire_set="corner")
    straight = np.column_stack([np.linspace(0.0, 100.0, 1001), np.zeros(1001)])  # goal index 1000
    poses = start_poses(env, [corner_wire(), straight], np.random.default_rng(4), lateral=0.5, heading=0.1, window=10.0)
    assert len(poses) == 2
    (x0, y0, t0), (x1, y1, t1) = poses
    assert env.goal_index == 1000 and np.array_equal(env.wire, straight)  # the env was reset to each wire in turn
    assert 29.5 <= x0 <= 30.5 and 20.0 <= y0 < 30.0 and abs(t0 - math.pi / 2) <= 0.1  # the north leg's last 10 (goal: its end)
    assert 90.0 <= x1 < 100.0 and abs(y1) <= 0.5 and abs(t1) <= 0.1
    for wire, pose in zip([corner_wire(), straight], poses):
        env.reset(options={"wire": wire})
        assert not env.hits_at(pose)
    stub = AcrossTheWire()
    assert start_poses(env, [corner_wire()], stub, lateral=0.0, heading=math.pi / 2) == [None]
    assert stub.draws == 2 * ATTEMPTS


def test_hits_at_is_the_step_hit_test_and_needs_a_reset():
    env = BuzzWireEnv()
    with pytest.raises(RuntimeError):
        env.hits_at((0.0, 0.0, 0.0))
    env.reset(options={"wire": corner_wire()})
    assert not env.hits_at((5.0, 0.0, 0.0))
    assert env.hits_at((5.0, 0.0, math.pi / 2))  # the wire along the loop's long axis
    assert env.hits_at((5.0, 4.5, 0.0))  # the wire on the loop's right edge
    from buzzwire.actions import transition

    outcomes = []
    for pose, action in [((5.0, 3.4, 0.0), 22), ((5.0, 3.4, 0.0), 4), ((5.0, 0.0, 0.3), 14), ((5.0, 0.0, 0.0), 16)]:
        env.reset(options={"wire": corner_wire(), "pose": pose})
        predicted = env.hits_at(transition(pose, env._moves[action], "local"))
        assert env.step(action)[4]["hit"] == predicted  # what the step itself reports
        outcomes.append(predicted)
    assert outcomes == [True, False, False, False]  # sideways onto the wire hits, the rest does not


def scenario(**run):
    return Scenario.model_validate(
        {"env": {"amp_max": 20.0, "percent_sine": 0.75},
         "learner": {"epsilon_decay_steps": 300},
         "run": {"steps": 3000, "validation_interval": 3000, "max_episode_steps": 50, **run}}
    )


def starts(sc):
    """The starting progress index of every training episode of a short run."""
    env = make_env(sc)
    agent = make_agent(sc, env.config.feature_sizes)
    first = []
    reset = env.reset

    def recording_reset(**kwargs):
        out = reset(**kwargs)
        first.append(out[1]["progress_index"])
        return out

    env.reset = recording_reset
    train_steps(env, agent, sc, np.random.default_rng(sc.run.seed), on_interval=lambda s, e: None, log=TrainingLog())
    return first, agent


def test_training_episodes_start_along_the_wire_with_exploring_starts_and_at_the_origin_without():
    plain, _ = starts(scenario())
    assert set(plain) == {0}
    explored, agent = starts(scenario(exploring_starts=1.0))
    along = [p for p in explored if p > 0]
    assert len(along) > 40 and max(along) > 500  # 60 episodes of <= 50 steps, each restarted along the wire
    again, twin = starts(scenario(exploring_starts=1.0))
    assert again == explored and np.array_equal(agent.learner.theta, twin.learner.theta)  # seeded


def test_start_lateral_must_keep_the_wire_inside_the_loop():
    with pytest.raises(ValueError, match="start_lateral"):
        scenario(exploring_starts=0.5, start_lateral=4.0)  # diameter 10, thickness 1: below 4
    assert scenario(exploring_starts=0.5, start_lateral=3.5).run.start_lateral == 3.5
    assert scenario(start_lateral=4.0).run.exploring_starts == 0.0  # unused without exploring starts


def test_a_start_window_draws_only_the_last_stretch_before_the_goal():
    from buzzwire.starts import first_start_index

    wire = corner_wire()  # arc length 0.1 per point: the goal point 450 is 45 along the wire
    assert first_start_index(wire, 450, None) == 0
    assert first_start_index(wire, 450, 10.0) == 350 and first_start_index(wire, 450, 100.0) == 0
    rng = np.random.default_rng(4)
    drawn = set()
    for _ in range(300):
        x, y, _ = draw_pose(wire, 450, rng, lateral=0.0, heading=0.0, window=10.0)
        drawn.add(int(np.flatnonzero((wire[:, 0] == x) & (wire[:, 1] == y))[0]))
    assert min(drawn) == 350 and max(drawn) == 449  # the whole stretch, nothing before it
