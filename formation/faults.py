"""Fault and noise models of real e-pucks (issue 9): pure functions and a small stateful `Faults`.

The env calls exactly two hooks per control period (`formation.env.FormationEnv`):

    distances = faults.distort_readings(distances, rng)  # right after the IR scan, (R, 8) m
    commands = faults.distort_wheels(commands, rng)      # right before set_wheel_speeds, (R, 2) m/s

Row 0 is the leader and is never touched; the faults apply to the followers chosen in
`scenario.faults.followers` (all by default). `distort_wheels` runs once per control period and is
the clock of the slow processes (ambient light, wheel drift): `distort_readings` also runs after a
re-placement, so it only *reads* the slow state. With every fault off (the default) both hooks
return their input object unchanged and draw nothing from the generator, so seeded results stay
bit-identical. The random draws come from the env's generator, in a fixed order (docstrings).

Models (all seeded, all off by default; SPEC §3 and the poster's "lighting distorts the readings"):

| fault | model | scenario key |
|---|---|---|
| IR noise | d + N(0, σ) on finite readings, > range → nothing | `faults.ir_sigma_m` |
| ambient light | activation a = 1 − d/range → clip((1 + g)·a + o, 0, 1); o, g Ornstein-Uhlenbeck | `faults.ambient.*` |
| dead sensor | reads nothing (`inf`) | `faults.sensor.mode: dead` |
| stuck sensor | keeps `stuck_m`, or the first reading after reset | `faults.sensor.mode: stuck` |
| wheel noise | v + N(0, σ) per wheel and period | `faults.wheels.noise_sigma_m_s` |
| wheel drift | v + b, b a clamped random walk, std ≈ rate·√t | `faults.wheels.drift_*` |
| latency | the command of k periods ago (zeros at first) | `faults.latency_steps` |

Order inside `distort_readings`: noise, ambient light, dead/stuck sensor (the broken part is last:
a dead sensor reads nothing whatever the light). Inside `distort_wheels`: advance drift and ambient
processes, latency, then noise and drift bias, then clip to ±max speed.
"""

from __future__ import annotations

import math

import numpy as np

from formation.physics import epuck
from formation.scenario import Faults as FaultsConfig
from formation.scenario import Scenario


# --------------------------------------------------------------------------- pure functions


def reading_noise(distances: np.ndarray, noise_m: np.ndarray, range_m: float) -> np.ndarray:
    """Add `noise_m` to the readings: clipped at 0, beyond `range_m` (and `inf` + noise) reads `inf`.

    Same semantics as `formation.sensors.noise.gaussian_distance_noise`, with the noise given.
    """
    noisy = np.maximum(distances + noise_m, 0.0)
    return np.where(noisy <= range_m, noisy, np.inf)


def ambient_distortion(distances: np.ndarray, offset: np.ndarray | float, gain: np.ndarray | float, range_m: float) -> np.ndarray:
    """Ambient light in activation space: a = max(1 − d/range, 0) → a' = clip(gain·a + offset, 0, 1).

    `offset` and `gain` broadcast against `distances` (e.g. shape (R, 1): one per robot). An
    activation a' ≤ 0 reads `inf` (nothing); otherwise the reading is range·(1 − a'). A positive
    offset makes objects look nearer and sensors that saw nothing report phantom objects.
    """
    activation = np.maximum(1.0 - distances / range_m, 0.0)
    distorted = np.clip(gain * activation + offset, 0.0, 1.0)
    return np.where(distorted > 0.0, range_m * (1.0 - distorted), np.inf)


def override_sensor(distances: np.ndarray, index: int, values: np.ndarray | float) -> np.ndarray:
    """A copy of (R, K) `distances` with column `index` replaced by `values` (dead: `inf`)."""
    out = np.array(distances, dtype=np.float64)
    out[:, index] = values
    return out


def ou_step(x: np.ndarray, sigma: float, decay: float, normals: np.ndarray) -> np.ndarray:
    """Exact Ornstein-Uhlenbeck step: x·decay + σ·√(1 − decay²)·n, decay = exp(−dt/τ).

    Keeps a process started from its stationary law N(0, σ²) stationary.
    """
    return x * decay + sigma * math.sqrt(1.0 - decay * decay) * normals


def random_walk_step(x: np.ndarray, step_sigma: float, limit: float, normals: np.ndarray) -> np.ndarray:
    """Clamped random walk: clip(x + step_sigma·n, −limit, limit)."""
    return np.clip(x + step_sigma * normals, -limit, limit)


def actuate(commands: np.ndarray, bias: np.ndarray, noise: np.ndarray, max_speed: float) -> np.ndarray:
    """Wheel speeds the motors deliver: clip(commands + bias + noise, ±max_speed)."""
    return np.clip(commands + bias + noise, -max_speed, max_speed)


class CommandDelay:
    """Ring buffer of k commands: `push(c)` returns the command pushed k calls earlier (zeros first)."""

    def __init__(self, steps: int, shape: tuple[int, ...]):
        if steps < 1:
            raise ValueError(f"a delay needs steps >= 1, got {steps}")
        self.buffer = np.zeros((steps, *shape))
        """The k stored commands; `head` is the oldest."""
        self.head = 0
        """Index of the oldest command (the next one out)."""

    def push(self, command: np.ndarray) -> np.ndarray:
        """Store `command`, return the oldest stored one (a copy)."""
        out = self.buffer[self.head].copy()
        self.buffer[self.head] = command
        self.head = (self.head + 1) % len(self.buffer)
        return out

    def clear(self) -> None:
        """Back to k zero commands (robots at rest)."""
        self.buffer[:] = 0.0
        self.head = 0


# --------------------------------------------------------------------------- the stateful object


class Faults:
    """The faults of one env, built from `scenario.faults`; see the module docstring.

    `Faults(config, n_robots, dt=..., range_m=...)` or `Faults.from_scenario(scenario)`.
    State: ambient offset and gain deviation per affected robot, drift bias per affected wheel,
    the latency ring buffer, the stuck values; `reset()` clears it (the env calls it on reset).
    """

    def __init__(self, config: FaultsConfig, n_robots: int, *, dt: float, range_m: float,
                 max_wheel_speed_m_s: float = epuck.MAX_WHEEL_SPEED_M_S):
        self.config = config
        self.n_robots = n_robots
        self.dt = dt
        self.range_m = range_m
        self.max_wheel_speed_m_s = max_wheel_speed_m_s
        chosen = range(1, n_robots) if config.followers is None else config.followers
        if any(not 1 <= i < n_robots for i in chosen):
            raise ValueError(f"faults.followers {list(chosen)} outside follower_1 ... follower_{n_robots - 1}")
        self.rows = np.array(sorted(chosen), dtype=np.intp)
        """Robot indices (rows of readings and commands) the faults apply to."""
        self.enabled = config.enabled
        """False: both hooks return their input and draw nothing."""
        ambient, wheels = config.ambient, config.wheels
        self._ambient_on = bool(ambient.offset_sigma or ambient.gain_sigma)
        self._ambient_decay = math.exp(-dt / ambient.time_constant_s)
        self._drift_step = wheels.drift_m_s_per_sqrt_s * math.sqrt(dt)
        self._delay = CommandDelay(config.latency_steps, (len(self.rows), 2)) if config.latency_steps else None
        self._out = np.zeros((n_robots, 2))
        self.reset()

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Faults:
        """The faults of `scenario` for its leader + followers."""
        return cls(scenario.faults, scenario.followers.count + 1, dt=scenario.world.dt, range_m=scenario.sensors.range_m)

    def reset(self) -> None:
        """Clear every process (offset 0, gain 1, no bias, zero commands queued, nothing stuck yet)."""
        n = len(self.rows)
        self.ambient_offset = np.zeros(n)
        """Current activation offset o per affected robot."""
        self.ambient_gain = np.zeros(n)
        """Current gain deviation g per affected robot (gain = 1 + g)."""
        self.bias = np.zeros((n, 2))
        """Current drift bias per affected robot and wheel, m/s."""
        stuck = self.config.sensor.stuck_m
        self.stuck = None if stuck is None else np.full(n, stuck if stuck <= self.range_m else np.inf)
        """Frozen value of the stuck sensor per affected robot (None until the first reading)."""
        if self._delay is not None:
            self._delay.clear()

    # ------------------------------------------------------------------ hooks
    def distort_readings(self, distances: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(R, 8) readings → distorted readings (a new array; the input itself if all faults are off).

        Draws: one normal per affected reading when `ir_sigma_m` > 0 (rows in `self.rows` order).
        """
        if not self.enabled:
            return distances
        cfg = self.config
        rows = self.rows
        part = distances[rows]
        if cfg.ir_sigma_m > 0.0:
            part = reading_noise(part, rng.normal(0.0, cfg.ir_sigma_m, size=part.shape), self.range_m)
        if self._ambient_on:
            part = ambient_distortion(part, self.ambient_offset[:, None], 1.0 + self.ambient_gain[:, None], self.range_m)
        sensor = cfg.sensor
        if sensor.mode == "dead":
            part = override_sensor(part, sensor.index, np.inf)
        elif sensor.mode == "stuck":
            if self.stuck is None:
                self.stuck = part[:, sensor.index].copy()
            part = override_sensor(part, sensor.index, self.stuck)
        out = np.array(distances, dtype=np.float64)
        out[rows] = part
        return out

    def distort_wheels(self, commands: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(R, 2) wheel speed commands (m/s) → delivered speeds; advances the slow processes one period.

        Returns the input itself if all faults are off, else an internal buffer (overwritten at the
        next call). Draws, in order: drift (n, 2), ambient offset (n), ambient gain (n), wheel
        noise (n, 2), each only when that fault is on (n = affected robots).
        """
        if not self.enabled:
            return commands
        cfg = self.config
        rows, n = self.rows, len(self.rows)
        if self._drift_step > 0.0:
            self.bias = random_walk_step(self.bias, self._drift_step, cfg.wheels.drift_max_m_s, rng.standard_normal((n, 2)))
        if cfg.ambient.offset_sigma > 0.0:
            self.ambient_offset = ou_step(self.ambient_offset, cfg.ambient.offset_sigma, self._ambient_decay, rng.standard_normal(n))
        if cfg.ambient.gain_sigma > 0.0:
            self.ambient_gain = ou_step(self.ambient_gain, cfg.ambient.gain_sigma, self._ambient_decay, rng.standard_normal(n))
        wanted = commands[rows]
        if self._delay is not None:
            wanted = self._delay.push(wanted)
        sigma = cfg.wheels.noise_sigma_m_s
        noise = rng.normal(0.0, sigma, size=(n, 2)) if sigma > 0.0 else 0.0
        out = self._out
        out[:] = commands
        out[rows] = actuate(wanted, self.bias, noise, self.max_wheel_speed_m_s)
        return out

    # ------------------------------------------------------------------ checkpoints
    def get_state(self) -> dict[str, np.ndarray]:
        """Plain arrays from which `set_state` restores every process exactly."""
        state = {"ambient_offset": self.ambient_offset, "ambient_gain": self.ambient_gain, "bias": self.bias}
        if self.stuck is not None:
            state["stuck"] = self.stuck
        if self._delay is not None:
            state["delay_buffer"] = self._delay.buffer
            state["delay_head"] = np.array(self._delay.head)
        return {key: np.array(value) for key, value in state.items()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what `get_state` returned."""
        self.ambient_offset = np.array(state["ambient_offset"], dtype=np.float64)
        self.ambient_gain = np.array(state["ambient_gain"], dtype=np.float64)
        self.bias = np.array(state["bias"], dtype=np.float64)
        self.stuck = np.array(state["stuck"], dtype=np.float64) if "stuck" in state else None
        if self._delay is not None:
            self._delay.buffer[:] = state["delay_buffer"]
            self._delay.head = int(state["delay_head"])
