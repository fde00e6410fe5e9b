"""Optional, seeded distortions of proximity readings: Gaussian range noise and ambient light.

Both are off by default (``NoiseConfig()`` changes nothing and draws nothing from the generator).
SPEC §3: the Webots e-puck table gives a relative noise of 0.2-4.9 % and Enki adds Gaussian noise;
the poster reports that ambient lighting heavily distorts the real robots' readings. Ambient light
is modelled in activation space (``a = 1 - d / range``): a common offset plus a per-sensor
Gaussian part, so bright light (> 0) makes objects look nearer and can create phantom readings,
and a negative offset makes objects look farther or vanish.
"""

from dataclasses import dataclass

import numpy as np

from formation.sensors.proximity import RANGE_M


@dataclass(frozen=True)
class NoiseConfig:
    """Noise applied to (R, K) sensor distances after ``scan``; all zero = off."""

    distance_sigma_m: float = 0.0
    """Standard deviation in m of Gaussian noise added to every finite distance."""
    ambient_offset: float = 0.0
    """Activation offset from ambient light shared by all sensors (+ = nearer / phantom hits)."""
    ambient_sigma: float = 0.0
    """Standard deviation of an extra per-sensor activation offset, drawn at every call."""

    def __post_init__(self) -> None:
        if self.distance_sigma_m < 0.0 or self.ambient_sigma < 0.0:
            raise ValueError("noise standard deviations must be >= 0")

    @property
    def enabled(self) -> bool:
        """True when any distortion is switched on."""
        return bool(self.distance_sigma_m or self.ambient_offset or self.ambient_sigma)


def gaussian_distance_noise(
    distances: np.ndarray, sigma_m: float, rng: np.random.Generator, range_m: float = RANGE_M
) -> np.ndarray:
    """Add N(0, sigma_m) to finite distances; clip at 0, and beyond ``range_m`` read ``inf``.

    Draws one normal per element (also for ``inf`` entries) so the stream does not depend on the
    layout. Returns a new array.
    """
    d = np.asarray(distances, dtype=np.float64)
    noisy = np.maximum(d + rng.normal(0.0, sigma_m, size=d.shape), 0.0)
    return np.where(noisy <= range_m, noisy, np.inf)


def ambient_light_offset(
    distances: np.ndarray,
    offset: float,
    sigma: float,
    rng: np.random.Generator,
    range_m: float = RANGE_M,
) -> np.ndarray:
    """Shift activations ``1 - d / range_m`` by ``offset + N(0, sigma)``, clipped to [0, 1].

    An activation <= 0 reads ``inf`` (nothing). Draws one normal per element when sigma > 0.
    Returns a new array.
    """
    d = np.asarray(distances, dtype=np.float64)
    shift = offset + (rng.normal(0.0, sigma, size=d.shape) if sigma > 0.0 else 0.0)
    act = np.minimum(np.maximum(1.0 - d / range_m, 0.0) + shift, 1.0)
    return np.where(act > 0.0, range_m * (1.0 - act), np.inf)


def apply_noise(
    distances: np.ndarray,
    config: NoiseConfig,
    rng: np.random.Generator,
    range_m: float = RANGE_M,
) -> np.ndarray:
    """Apply the distortions of ``config`` in order (range noise, then ambient light).

    With everything off the input is returned unchanged (same object) and ``rng`` is not used.
    """
    if not config.enabled:
        return distances
    out = np.asarray(distances, dtype=np.float64)
    if config.distance_sigma_m > 0.0:
        out = gaussian_distance_noise(out, config.distance_sigma_m, rng, range_m)
    if config.ambient_offset or config.ambient_sigma:
        out = ambient_light_offset(out, config.ambient_offset, config.ambient_sigma, rng, range_m)
    return out
