"""The stateful `Faults`: off = untouched and no draws; each fault on its own; checkpoint state."""

import math

import numpy as np
import pytest

from formation.faults import Faults
from formation.scenario import Faults as FaultsConfig
from formation.scenario import Scenario

DT, RANGE, VMAX = 0.05, 0.15, 0.128


def make(n_robots=3, **fields):
    return Faults(FaultsConfig.model_validate(fields), n_robots, dt=DT, range_m=RANGE)


def readings(n_robots=3, seed=0):
    d = np.random.default_rng(seed).uniform(0.0, 0.14, (n_robots, 8))
    d[:, 3] = np.inf
    return d


def test_all_off_returns_the_input_object_and_draws_nothing():
    faults = make()
    assert not faults.enabled
    rng = np.random.default_rng(3)
    before = rng.bit_generator.state
    d, c = readings(), np.full((3, 2), 0.05)
    for _ in range(5):
        assert faults.distort_readings(d, rng) is d
        assert faults.distort_wheels(c, rng) is c
    assert rng.bit_generator.state == before


def test_scenario_default_is_off_and_from_scenario_sizes_rows():
    faults = Faults.from_scenario(Scenario())
    assert not faults.enabled and list(faults.rows) == [1, 2, 3, 4]
    picked = Faults.from_scenario(Scenario().with_overrides({"faults.latency_steps": 1, "faults.followers": [3, 1]}))
    assert list(picked.rows) == [1, 3]


def test_followers_outside_the_env_are_refused():
    with pytest.raises(ValueError):
        make(n_robots=3, latency_steps=1, followers=[3])


def test_dead_sensor_reads_nothing_on_chosen_followers_only():
    faults = make(n_robots=4, sensor={"mode": "dead", "index": 7}, followers=[2])
    d = readings(4)
    out = faults.distort_readings(d, np.random.default_rng(0))
    assert np.all(out[2, 7] == np.inf)
    assert np.array_equal(np.delete(out, 7, axis=1), np.delete(d, 7, axis=1))
    assert np.array_equal(out[[0, 1, 3]], d[[0, 1, 3]])  # leader and the other followers untouched


def test_stuck_sensor_freezes_the_first_reading_until_reset():
    faults = make(sensor={"mode": "stuck", "index": 0})
    rng = np.random.default_rng(0)
    first = readings(seed=1)
    faults.distort_readings(first, rng)
    for seed in range(2, 6):
        out = faults.distort_readings(readings(seed=seed), rng)
        assert np.array_equal(out[1:, 0], first[1:, 0])
        assert np.array_equal(out[1:, 1:], readings(seed=seed)[1:, 1:])
    faults.reset()
    again = readings(seed=9)
    assert np.array_equal(faults.distort_readings(again, rng)[1:, 0], again[1:, 0])


def test_stuck_at_a_given_value_and_beyond_range_reads_nothing():
    assert np.all(make(sensor={"mode": "stuck", "index": 2, "stuck_m": 0.04}).distort_readings(readings(), None)[1:, 2] == 0.04)
    assert np.all(make(sensor={"mode": "stuck", "index": 2, "stuck_m": 0.5}).distort_readings(readings(), None)[1:, 2] == np.inf)


def test_ir_noise_spread_and_leader_row_untouched():
    faults = make(n_robots=201, ir_sigma_m=0.005)
    d = np.full((201, 8), 0.07)
    out = faults.distort_readings(d, np.random.default_rng(2))
    assert np.array_equal(out[0], d[0])
    assert (out[1:] - 0.07).std() == pytest.approx(0.005, rel=0.05)
    assert (out[1:] - 0.07).mean() == pytest.approx(0.0, abs=0.0005)


def test_latency_through_the_hook_delays_followers_by_k_periods():
    faults = make(latency_steps=2)
    rng = np.random.default_rng(0)
    sent = [np.full((3, 2), 0.01 * (k + 1)) for k in range(6)]
    got = [faults.distort_wheels(c, rng).copy() for c in sent]
    for k in range(6):
        assert np.array_equal(got[k][0], sent[k][0])  # the leader is never delayed
        expected = np.zeros(2) if k < 2 else sent[k - 2][1]
        assert np.array_equal(got[k][1], expected) and np.array_equal(got[k][2], expected)


def test_wheel_noise_spread():
    faults = make(n_robots=301, wheels={"noise_sigma_m_s": 0.01})
    out = faults.distort_wheels(np.zeros((301, 2)), np.random.default_rng(4))
    assert np.all(out[0] == 0.0)
    assert out[1:].std() == pytest.approx(0.01, rel=0.06)


def test_drift_bias_is_a_random_walk_of_the_given_rate_and_persists():
    rate = 0.002
    faults = make(n_robots=2001, wheels={"drift_m_s_per_sqrt_s": rate, "drift_max_m_s": 0.128})
    rng = np.random.default_rng(5)
    command = np.full((2001, 2), 0.05)
    for _ in range(200):  # 10 s
        out = faults.distort_wheels(command, rng)
    offset = out[1:] - 0.05
    assert offset.std() == pytest.approx(rate * math.sqrt(200 * DT), rel=0.05)
    assert np.allclose(offset, faults.bias, rtol=0, atol=1e-15)  # the delivered speed carries the current bias


def test_ambient_processes_wander_to_their_stationary_spread():
    faults = make(n_robots=2001, ambient={"offset_sigma": 0.1, "gain_sigma": 0.2, "time_constant_s": 0.5})
    rng = np.random.default_rng(6)
    for _ in range(200):  # 20 time constants
        faults.distort_wheels(np.zeros((2001, 2)), rng)
    assert faults.ambient_offset.std() == pytest.approx(0.1, rel=0.06)
    assert faults.ambient_gain.std() == pytest.approx(0.2, rel=0.06)
    d = np.full((2001, 8), 0.075)
    out = faults.distort_readings(d, rng)
    expected = np.clip((1 + faults.ambient_gain) * 0.5 + faults.ambient_offset, 0, 1)
    assert np.allclose(out[1:, 0], np.where(expected > 0, RANGE * (1 - expected), np.inf))


def test_readings_do_not_advance_the_slow_processes():
    faults = make(ambient={"offset_sigma": 0.1})
    rng = np.random.default_rng(0)
    faults.distort_wheels(np.zeros((3, 2)), rng)
    offset = faults.ambient_offset.copy()
    for _ in range(3):
        faults.distort_readings(readings(), rng)
    assert np.array_equal(faults.ambient_offset, offset)


def test_get_state_set_state_continues_exactly():
    fields = dict(ir_sigma_m=0.003, ambient={"offset_sigma": 0.1, "gain_sigma": 0.1}, sensor={"mode": "stuck", "index": 1},
                  wheels={"noise_sigma_m_s": 0.005, "drift_m_s_per_sqrt_s": 0.003}, latency_steps=2)
    a, b = make(**fields), make(**fields)
    rng = np.random.default_rng(8)

    def run(faults, rng, steps, seed0):
        out = []
        for k in range(steps):
            out.append(faults.distort_wheels(np.full((3, 2), 0.001 * k), rng).copy())
            out.append(faults.distort_readings(readings(seed=seed0 + k), rng))
        return out

    run(a, rng, 30, 0)
    saved, rng_state = a.get_state(), rng.bit_generator.state
    expected = run(a, rng, 30, 100)
    b.set_state(saved)
    rng_b = np.random.default_rng()
    rng_b.bit_generator.state = rng_state
    got = run(b, rng_b, 30, 100)
    assert all(np.array_equal(x, y) for x, y in zip(expected, got))
