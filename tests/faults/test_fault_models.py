"""The pure fault models of formation.faults, checked against hand computations and independent references."""

import math
from collections import deque

import numpy as np
import pytest

from formation.faults import (
    CommandDelay, actuate, ambient_distortion, ou_step, override_sensor, random_walk_step, reading_noise,
)
from formation.sensors.noise import gaussian_distance_noise

RANGE = 0.15


def test_reading_noise_matches_the_sensors_noise_function_draw_for_draw():
    d = np.array([[0.01, 0.149, np.inf, 0.0], [0.07, np.inf, 0.12, 0.03]])
    ours = reading_noise(d, np.random.default_rng(5).normal(0.0, 0.01, size=d.shape), RANGE)
    theirs = gaussian_distance_noise(d, 0.01, np.random.default_rng(5), RANGE)
    assert np.array_equal(ours, theirs)


def test_reading_noise_by_hand():
    d = np.array([0.10, 0.02, 0.14, np.inf])
    got = reading_noise(d, np.array([0.01, -0.05, 0.02, -1.0]), RANGE)
    # 0.11 stays; 0.02 - 0.05 clips at 0; 0.16 > range reads nothing; inf - 1 is still inf
    assert got[0] == pytest.approx(0.11) and got[1] == 0.0 and got[2] == np.inf and got[3] == np.inf


def test_ambient_distortion_by_hand():
    # d = 0.075 -> activation 0.5; gain 1.2, offset 0.1 -> 0.7 -> d = 0.15 * 0.3 = 0.045
    assert ambient_distortion(np.array([0.075]), 0.1, 1.2, RANGE)[0] == pytest.approx(0.045)
    # nothing sensed (activation 0) + offset 0.2 -> a phantom object at 0.15 * 0.8 = 0.12
    assert ambient_distortion(np.array([np.inf]), 0.2, 1.0, RANGE)[0] == pytest.approx(0.12)
    # a dark offset pushes a real object out of sight
    assert ambient_distortion(np.array([0.075]), -0.6, 1.0, RANGE)[0] == np.inf
    # saturates at activation 1: the reading is 0
    assert ambient_distortion(np.array([0.01]), 0.5, 2.0, RANGE)[0] == 0.0


def test_ambient_distortion_is_identity_at_gain_one_offset_zero_and_broadcasts_per_robot():
    d = np.array([[0.0, 0.05, 0.1499, np.inf], [0.02, 0.03, np.inf, 0.14]])
    assert np.allclose(ambient_distortion(d, 0.0, 1.0, RANGE), d, rtol=0, atol=1e-15)
    per_robot = ambient_distortion(d, np.array([[0.0], [0.2]]), np.array([[1.0], [1.0]]), RANGE)
    assert np.allclose(per_robot[0], d[0], atol=1e-15)
    # +0.2 activation = 0.03 m nearer, clipped at 0; nothing sensed becomes a phantom at 0.12 m
    assert np.allclose(per_robot[1], [0.0, 0.0, 0.12, 0.14 - 0.03], atol=1e-12)


def test_override_sensor_copies():
    d = np.arange(16.0).reshape(2, 8)
    out = override_sensor(d, 3, np.inf)
    assert np.all(out[:, 3] == np.inf) and d[0, 3] == 3.0
    assert np.array_equal(np.delete(out, 3, axis=1), np.delete(d, 3, axis=1))


def test_ou_step_exact_decay_and_stationary_law():
    x = np.array([1.0, -2.0])
    assert np.array_equal(ou_step(x, 0.3, 0.9, np.zeros(2)), x * 0.9)
    rng = np.random.default_rng(0)
    sigma, decay, n = 0.2, math.exp(-0.05 / 2.0), 20_000
    start = rng.normal(0.0, sigma, n)
    x = start.copy()
    for _ in range(40):
        x = ou_step(x, sigma, decay, rng.standard_normal(n))
    assert x.std() == pytest.approx(sigma, rel=0.03)  # stationary
    correlation = np.corrcoef(start, x)[0, 1]
    assert correlation == pytest.approx(decay**40, abs=0.02)  # exp(-t / tau) with t = 2 s, tau = 2 s


def test_random_walk_grows_like_sqrt_t_and_stays_clamped():
    rng = np.random.default_rng(1)
    x = np.zeros(20_000)
    for _ in range(100):
        x = random_walk_step(x, 0.01, 10.0, rng.standard_normal(x.shape))
    assert x.std() == pytest.approx(0.01 * math.sqrt(100), rel=0.03)
    clamped = random_walk_step(np.array([0.029, -0.029]), 1.0, 0.03, np.array([5.0, -5.0]))
    assert np.array_equal(clamped, [0.03, -0.03])


def test_actuate_adds_and_clips():
    got = actuate(np.array([[0.1, -0.1]]), np.array([[0.05, 0.0]]), np.array([[0.0, -0.05]]), 0.128)
    assert np.allclose(got, [[0.128, -0.128]])


@pytest.mark.parametrize("k", [1, 2, 3])
def test_command_delay_equals_a_deque_reference(k):
    delay = CommandDelay(k, (2,))
    reference = deque([np.zeros(2)] * k)
    rng = np.random.default_rng(k)
    for _ in range(20):
        command = rng.normal(size=2)
        reference.append(command)
        assert np.array_equal(delay.push(command), reference.popleft())
    delay.clear()
    assert np.array_equal(delay.push(np.ones(2)), np.zeros(2))


def test_command_delay_needs_a_positive_length():
    with pytest.raises(ValueError):
        CommandDelay(0, (2,))
