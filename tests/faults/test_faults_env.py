"""The two fault hooks inside FormationEnv: off changes nothing, on acts where it should, all seeded."""

import numpy as np
import pytest

from formation.env import FormationEnv
from formation.scenario import Scenario, load_scenario
from formation.yamlconfig import ConfigError

SMALL = Scenario().with_overrides({"followers.count": 2})


def rollout(env, steps=120, seed=3):
    env.reset(seed=seed)
    rng = np.random.default_rng(11)
    poses, readings = [], []
    for _ in range(steps):
        env.step({agent: rng.uniform(-1, 1, 2) for agent in env.possible_agents})
        poses.append(env.poses.copy())
        readings.append(env.readings.copy())
    return np.array(poses), np.array(readings), env._rng.bit_generator.state


class _Identity:
    """What the env did before the hooks existed."""

    def reset(self):
        pass

    def distort_readings(self, distances, rng):
        return distances

    def distort_wheels(self, commands, rng):
        return commands


def test_default_faults_leave_every_seeded_result_bit_identical():
    env = FormationEnv(SMALL)
    assert not env.faults.enabled
    plain = FormationEnv(SMALL)
    plain.faults = _Identity()
    got, expected = rollout(env), rollout(plain)
    assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])
    assert got[2] == expected[2]  # the env's generator drew exactly the same numbers


def test_faults_on_are_seeded_and_change_the_run():
    faulty = SMALL.with_overrides({"faults.ir_sigma_m": 0.01, "faults.wheels.noise_sigma_m_s": 0.01,
                                   "faults.ambient.offset_sigma": 0.1, "faults.latency_steps": 1})
    a, b = rollout(FormationEnv(faulty)), rollout(FormationEnv(faulty))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    clean = rollout(FormationEnv(SMALL))
    assert not np.array_equal(a[0], clean[0])


def test_latency_keeps_followers_at_rest_for_k_periods():
    env = FormationEnv(SMALL.with_overrides({"faults.latency_steps": 3}))
    env.reset(seed=0)
    start = env.poses.copy()
    for k in range(5):
        env.step({agent: np.array([1.0, 1.0]) for agent in env.possible_agents})
        moved = np.hypot(*(env.poses[1:, :2] - start[1:, :2]).T)
        if k < 3:
            assert np.all(moved < 1e-9), k  # the full-speed command is still in the pipe
        else:
            assert np.all(moved > 1e-3), k
    assert np.hypot(*(env.poses[0, :2] - start[0, :2])) > 1e-3  # the leader is never delayed


def test_dead_front_sensor_in_the_env_reads_nothing_for_the_chosen_follower():
    env = FormationEnv(SMALL.with_overrides({"faults.sensor.mode": "dead", "faults.sensor.index": 0, "faults.followers": [1]}))
    _, readings, _ = rollout(env, steps=40)
    assert np.all(readings[:, 1, 0] == np.inf)
    assert np.isfinite(readings[:, 2, 0]).any()  # follower_2's ps0 still works


def test_faults_section_in_yaml_and_its_errors_name_file_and_line(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("followers:\n  count: 2\nfaults:\n  latency_steps: 2\n  wheels:\n    drift_m_s_per_sqrt_s: 0.002\n")
    scenario = load_scenario(good)
    assert scenario.faults.latency_steps == 2 and scenario.faults.enabled
    bad = tmp_path / "bad.yaml"
    bad.write_text("faults:\n  ambient:\n    offset_sigma: 0.1\n    colour: red\n")
    with pytest.raises(ConfigError, match=r"bad.yaml:4:5: faults.ambient.colour: unknown key"):
        load_scenario(bad)
    beyond = tmp_path / "beyond.yaml"
    beyond.write_text("followers:\n  count: 2\nfaults:\n  latency_steps: 1\n  followers: [3]\n")
    with pytest.raises(ConfigError, match="faults.followers lists follower 3, but followers.count is 2"):
        load_scenario(beyond)
