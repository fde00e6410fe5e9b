"""Noise hooks: off by default, seeded, and doing what their docstrings say."""

import numpy as np
import pytest

from formation.sensors.noise import (
    NoiseConfig,
    ambient_light_offset,
    apply_noise,
    gaussian_distance_noise,
)
from formation.sensors.proximity import RANGE_M

D = np.array([[0.01, 0.05, np.inf, 0.149, 0.0, np.inf, 0.1, 0.12]])


class CountingGenerator:
    """Wraps a Generator and counts draws, to prove that 'off' consumes nothing."""

    def __init__(self):
        self.calls = 0

    def normal(self, *args, **kwargs):
        self.calls += 1
        return np.random.default_rng(0).normal(*args, **kwargs)


def test_off_by_default_is_identity_and_draws_nothing():
    cfg = NoiseConfig()
    assert not cfg.enabled
    rng = CountingGenerator()
    assert apply_noise(D, cfg, rng) is D
    assert rng.calls == 0


def test_same_seed_same_noise_different_seed_different():
    cfg = NoiseConfig(distance_sigma_m=0.005, ambient_offset=0.05, ambient_sigma=0.02)
    a = apply_noise(D, cfg, np.random.default_rng(7))
    b = apply_noise(D, cfg, np.random.default_rng(7))
    c = apply_noise(D, cfg, np.random.default_rng(8))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_gaussian_noise_statistics_and_limits():
    rng = np.random.default_rng(1)
    d = np.full((20000, 1), 0.07)
    noisy = gaussian_distance_noise(d, 0.004, rng)
    assert noisy.mean() == pytest.approx(0.07, abs=2e-4)
    assert noisy.std() == pytest.approx(0.004, rel=0.03)
    out = gaussian_distance_noise(D, 0.01, np.random.default_rng(2))
    assert np.isinf(out[0, [2, 5]]).all()  # nothing stays nothing
    assert (out[np.isfinite(out)] >= 0.0).all() and (out[np.isfinite(out)] <= RANGE_M).all()
    # pushed past the range -> not detected
    assert np.isinf(gaussian_distance_noise(np.array([RANGE_M]), 1.0, _Fixed(1.0))).all()
    assert gaussian_distance_noise(np.array([0.01]), 1.0, _Fixed(-1.0))[0] == 0.0


class _Fixed:
    """A generator whose normal() returns loc + scale * value exactly."""

    def __init__(self, value):
        self.value = value

    def normal(self, loc, scale, size=None):
        return loc + scale * np.full(size if size is not None else (), self.value)


def test_ambient_offset_in_activation_space_by_hand():
    rng = np.random.default_rng(0)
    d = np.array([0.075, np.inf, 0.0, 0.14])  # activations 0.5, 0, 1, 0.0667
    out = ambient_light_offset(d, 0.1, 0.0, rng)
    expected = [RANGE_M * 0.4, RANGE_M * 0.9, 0.0, RANGE_M * (1 - 0.1 - 1 / 15)]
    np.testing.assert_allclose(out, expected)
    dark = ambient_light_offset(d, -0.1, 0.0, rng)
    np.testing.assert_allclose(dark[[0, 2]], [RANGE_M * 0.6, RANGE_M * 0.1])
    assert np.isinf(dark[[1, 3]]).all()  # weak reading vanishes
    jitter = ambient_light_offset(d, 0.0, 1.0, _Fixed(0.2))
    np.testing.assert_allclose(jitter[:2], [RANGE_M * 0.3, RANGE_M * 0.8])


def test_config_validation():
    with pytest.raises(ValueError):
        NoiseConfig(distance_sigma_m=-1.0)
    assert NoiseConfig(ambient_offset=0.1).enabled
