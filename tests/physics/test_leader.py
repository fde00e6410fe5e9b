import math

import numpy as np
import pytest

from formation.physics.leader import Leader, LeaderConfig, line_position
from formation.physics.track import Circle, Ellipse, RoundedRectangle
from formation.physics.world import World, line_up
from formation.sensors.floor import floor_readings


def run_leader(track, seed, laps=None, steps=None, start=None):
    """Leader alone in the real world; returns (|lateral offsets| per step, speeds, laps driven, poses)."""
    rng = np.random.default_rng(seed)
    world = World(1, poses=line_up(track, 1, 0.1) if start is None else start)
    leader = Leader()
    leader.reset(rng)
    offsets, speeds, trace = [], [], []
    progress = 0.0
    s_prev = track.project(world.poses()[:, :2])[0][0]
    k = 0
    while (laps is not None and progress < laps * track.length) or (steps is not None and k < steps):
        poses = world.poses()
        world.set_wheel_speeds(np.array([leader.command(floor_readings(track, poses)[0], rng)]))
        world.step()
        speeds.append(leader.speed_m_s)
        s, lateral = track.project(world.poses()[:, :2])
        offsets.append(abs(lateral[0]))
        progress += (s[0] - s_prev + track.length / 2) % track.length - track.length / 2
        s_prev = s[0]
        trace.append(world.poses()[0])
        k += 1
    return np.array(offsets), np.array(speeds), progress / track.length, np.array(trace)


def test_leader_stays_on_the_default_circle_for_ten_laps():
    offsets, speeds, laps, _ = run_leader(Circle(), seed=0, laps=10)
    assert laps >= 10
    assert offsets.mean() < 0.01 and offsets.max() < 0.03
    cfg = LeaderConfig()
    assert speeds.min() >= cfg.min_speed_m_s and speeds.max() <= cfg.max_speed_m_s
    assert speeds.std() > 0.005  # the speed really varies


def test_leader_follows_an_ellipse_and_recovers_from_an_offset_start():
    track = Ellipse()
    start = line_up(track, 1, 0.1)
    heading = start[0, 2]
    start[0, :2] += 0.015 * np.array([math.sin(heading), -math.cos(heading)])  # 1.5 cm right of the line
    offsets, _, laps, _ = run_leader(track, seed=1, laps=1, start=start)
    assert offsets[0] > 0.01
    assert offsets[200:].max() < 0.01  # settled after 10 s and stays on the line


def test_leader_follows_the_corners_of_a_rounded_rectangle():
    offsets, _, laps, _ = run_leader(RoundedRectangle(), seed=2, laps=1)
    assert laps >= 1 and offsets.mean() < 0.001 and offsets.max() < 0.003


def test_same_seed_same_poses_different_seed_different_speeds():
    a_offsets, a_speeds, _, a_trace = run_leader(Circle(), seed=7, steps=1000)
    b_offsets, b_speeds, _, b_trace = run_leader(Circle(), seed=7, steps=1000)
    _, c_speeds, _, c_trace = run_leader(Circle(), seed=8, steps=1000)
    assert np.array_equal(a_trace, b_trace) and np.array_equal(a_speeds, b_speeds)
    assert not np.allclose(a_speeds, c_speeds) and not np.allclose(a_trace, c_trace)


def test_line_position_centroid_by_hand():
    assert line_position(np.array([0.5, 1.0, 0.5]), 0.01) == 0.0
    assert line_position(np.array([1.0, 1.0, 0.0]), 0.01) == pytest.approx(0.005)
    assert line_position(np.array([0.0, 0.2, 0.6]), 0.01) == pytest.approx(-0.0075)
    assert line_position(np.zeros(3), 0.01) == 0.0


def test_command_turns_toward_the_line_and_searches_when_lost():
    rng = np.random.default_rng(0)
    leader = Leader(LeaderConfig(speed_std_m_s=0.0))
    leader.reset(rng)
    v_left, v_right = leader.command(np.array([0.0, 0.1, 0.9]), rng)  # line on the right
    assert v_right < v_left
    speed = leader.speed_m_s
    # pure pursuit by hand: omega = v 2 y / (L^2 + y^2), y = 0.01 * (0 - 0.9) / 1.0
    y = -0.009
    omega = speed * 2 * y / (0.03**2 + y**2)
    assert (v_right - v_left) / 0.053 == pytest.approx(omega)
    # line lost: keep turning right (where it was last seen), at the search rate
    v_left, v_right = leader.command(np.zeros(3), rng)
    assert (v_right - v_left) / 0.053 == pytest.approx(-1.5)
    assert max(abs(v_left), abs(v_right)) <= 0.128 + 1e-12


def test_sharp_turns_keep_curvature_within_the_wheel_limit():
    rng = np.random.default_rng(0)
    leader = Leader(LeaderConfig(min_speed_m_s=0.08, max_speed_m_s=0.08, lookahead_m=0.02))
    leader.reset(rng)
    v_left, v_right = leader.command(np.array([1.0, 0.0, 0.0]), rng)  # line far left: kappa = 2 y / (L^2 + y^2)
    y = 0.01
    kappa = 2 * y / (0.02**2 + y**2)  # 40 /m: 0.08 m/s would need a wheel at 0.08 + 3.2 * 0.0265 > 0.128
    assert max(abs(v_left), abs(v_right)) == pytest.approx(0.128)
    assert (v_right - v_left) / 0.053 / ((v_left + v_right) / 2) == pytest.approx(kappa)


def test_ou_speed_statistics_match_the_process():
    """Without clipping (wide bounds) the OU speed's mean and stationary std match the config."""
    cfg = LeaderConfig(min_speed_m_s=0.0, max_speed_m_s=0.128, speed_std_m_s=0.01, speed_time_constant_s=0.5)
    leader = Leader(cfg)
    rng = np.random.default_rng(2)
    leader.reset(rng)
    speeds = np.array([leader.speed_m_s for _ in range(40000) if leader.command(np.array([0.3, 1, 0.3]), rng)])
    assert speeds.mean() == pytest.approx(cfg.mean_speed_m_s, abs=0.001)
    assert speeds.std() == pytest.approx(0.01, rel=0.05)
    # lag-1 autocorrelation exp(-T / tau) = exp(-0.1)
    assert np.corrcoef(speeds[:-1], speeds[1:])[0, 1] == pytest.approx(math.exp(-0.1), abs=0.01)


def test_leader_config_validation():
    with pytest.raises(ValueError):
        LeaderConfig(min_speed_m_s=0.09, max_speed_m_s=0.08)
