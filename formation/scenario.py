"""Scenario files: the schema of a formation experiment, validated once (CONVENTIONS §7).

`load_scenario(path)` reads YAML through `formation.yamlconfig` (file:line:column errors, YAML 1.1
traps handled) into a frozen `Scenario`. Every field has one docstring line; derived values are
properties. `Scenario.digest` is a stable hash of the resolved scenario for provenance.
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from formation.yamlconfig import load_model


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, use_attribute_docstrings=True, allow_inf_nan=False)


class Track(_Frozen):
    kind: Literal["circle", "ellipse"] = "circle"
    """Shape of the closed line on the floor."""
    radius: float = Field(0.5, gt=0.05, le=5.0)
    """Circle radius in m (ellipse: semi-major axis along x)."""
    minor_radius: float | None = Field(None, gt=0.05, le=5.0)
    """Ellipse semi-minor axis along y in m (ellipse only)."""
    line_width: float = Field(0.02, gt=0.0, le=0.1)
    """Width of the dark line in m, seen by the leader's floor sensors."""

    @model_validator(mode="after")
    def _ellipse_needs_minor(self) -> Track:
        if self.kind == "ellipse" and self.minor_radius is None:
            raise ValueError("an ellipse track needs minor_radius")
        if self.kind == "circle" and self.minor_radius is not None:
            raise ValueError("minor_radius is only for kind: ellipse")
        return self


class World(_Frozen):
    track: Track = Track()
    """The line the leader follows."""
    arena_side: float = Field(1.6, gt=0.2, le=20.0)
    """Side of the square arena (walls) centred on the track, in m."""
    dt: float = Field(0.05, gt=0.001, le=0.5)
    """Control period in s (one env step)."""
    substeps: int = Field(4, ge=1, le=100)
    """Physics substeps per control period."""

    @model_validator(mode="after")
    def _track_fits(self) -> World:
        if self.track.radius + 0.1 > self.arena_side / 2:
            raise ValueError(f"track radius {self.track.radius} m does not fit in an arena of side {self.arena_side} m")
        return self


class Leader(_Frozen):
    speed_min: float = Field(0.03, gt=0.0, le=0.128)
    """Lowest forward speed of the leader's random speed process, m/s."""
    speed_max: float = Field(0.08, gt=0.0, le=0.128)
    """Highest forward speed of the leader's random speed process, m/s."""

    @model_validator(mode="after")
    def _ordered(self) -> Leader:
        if self.speed_min > self.speed_max:
            raise ValueError(f"speed_min {self.speed_min} > speed_max {self.speed_max}")
        return self


class Followers(_Frozen):
    count: int = Field(4, ge=1, le=64)
    """Number of followers in the line behind the leader."""
    distance_band: tuple[float, float] = (0.09, 0.17)
    """[min, max] allowed centre-to-centre distance to the robot in front, m; optimum = middle."""
    lost_after_s: float = Field(2.0, gt=0.0, le=60.0)
    """A follower that has not sensed its predecessor for this long is lost and re-placed."""

    @model_validator(mode="after")
    def _band(self) -> Followers:
        low, high = self.distance_band
        if not 0.074 < low < high:
            raise ValueError(f"distance_band must satisfy 0.074 (two body radii) < min < max, got [{low}, {high}]")
        return self

    @property
    def optimal_distance(self) -> float:
        """Middle of the allowed band (SPEC §5)."""
        return (self.distance_band[0] + self.distance_band[1]) / 2


class Noise(_Frozen):
    sigma_m: float = Field(0.0, ge=0.0, le=0.1)
    """Gaussian noise on each IR distance reading, m (0 = off)."""
    ambient_offset: float = Field(0.0, ge=-1.0, le=1.0)
    """Ambient-light distortion: offset added to each activation 1 - d/range (0 = off)."""
    ambient_sigma: float = Field(0.0, ge=0.0, le=1.0)
    """Ambient-light distortion: per-reading Gaussian spread of that offset (0 = off)."""


class Sensors(_Frozen):
    range_m: float = Field(0.15, gt=0.01, le=1.0)
    """IR cone range from the body surface, m (the poster's V-REP cones: ~15 cm)."""
    aperture_deg: float = Field(70.0, gt=0.0, lt=180.0)
    """Full opening angle of each IR cone, degrees (70: the estimator inverts the cones exactly; docs/sensors.md)."""
    noise: Noise = Noise()
    """Sensor noise hooks, all off by default."""

    @property
    def aperture_rad(self) -> float:
        return math.radians(self.aperture_deg)


class AmbientFault(_Frozen):
    offset_sigma: float = Field(0.0, ge=0.0, le=1.0)
    """Stationary std of the slowly wandering activation offset of each affected robot (0 = off)."""
    gain_sigma: float = Field(0.0, ge=0.0, le=1.0)
    """Stationary std of the activation gain around 1 of each affected robot (0 = off)."""
    time_constant_s: float = Field(20.0, gt=0.0, le=3600.0)
    """Correlation time of both Ornstein-Uhlenbeck processes, s (they start at 0 on reset)."""


class SensorFault(_Frozen):
    mode: Literal["none", "dead", "stuck"] = "none"
    """none, dead (the sensor reads nothing) or stuck (it keeps one value)."""
    index: int = Field(0, ge=0, le=7)
    """Which sensor fails: ps0 ... ps7 (formation.physics.epuck.IR_BEARINGS_RAD order)."""
    stuck_m: float | None = Field(None, ge=0.0, le=1.0)
    """Stuck reading in m from the body surface; None = the first reading after reset, frozen."""


class WheelFault(_Frozen):
    noise_sigma_m_s: float = Field(0.0, ge=0.0, le=0.128)
    """Std of white Gaussian noise added to each wheel speed every control period, m/s (0 = off)."""
    drift_m_s_per_sqrt_s: float = Field(0.0, ge=0.0, le=0.128)
    """Random-walk rate of a per-wheel speed bias: its std grows as this * sqrt(t), m/s (0 = off)."""
    drift_max_m_s: float = Field(0.03, gt=0.0, le=0.128)
    """The drifting bias is clamped to +- this, m/s."""


class Faults(_Frozen):
    ir_sigma_m: float = Field(0.0, ge=0.0, le=0.1)
    """Std of Gaussian noise on every IR distance reading, m (0 = off; adds to sensors.noise.sigma_m)."""
    ambient: AmbientFault = AmbientFault()
    """Ambient-light distortion of the IR activations: offset and gain changing slowly over time."""
    sensor: SensorFault = SensorFault()
    """One dead or stuck IR sensor."""
    wheels: WheelFault = WheelFault()
    """Wheel-speed noise and slow drift."""
    latency_steps: int = Field(0, ge=0, le=100)
    """Actuation latency: wheel commands take effect this many control periods late (0 = off)."""
    followers: tuple[int, ...] | None = None
    """Followers affected, by number i of follower_i; None = every follower (the leader never)."""

    @model_validator(mode="after")
    def _distinct_followers(self) -> Faults:
        if self.followers is not None:
            if not self.followers or min(self.followers) < 1 or len(set(self.followers)) != len(self.followers):
                raise ValueError(f"followers must list distinct follower numbers >= 1, got {list(self.followers)}")
        return self

    @property
    def enabled(self) -> bool:
        """True when any fault is switched on."""
        return bool(
            self.ir_sigma_m or self.ambient.offset_sigma or self.ambient.gain_sigma or self.sensor.mode != "none"
            or self.wheels.noise_sigma_m_s or self.wheels.drift_m_s_per_sqrt_s or self.latency_steps
        )


class State(_Frozen):
    source: Literal["sensors", "absolute"] = "sensors"
    """Where the (distance error, angular error) state comes from: IR estimate or ground truth."""
    distance_range: float = Field(0.06, gt=0.0, le=1.0)
    """Half-range of the distance-error log tiling, m (outside: clamped to the edge tiles)."""
    distance_finest: float = Field(0.01, gt=0.0, le=1.0)
    """Width of the central (finest) distance-error tile, m."""
    angle_range_deg: float = Field(90.0, gt=0.0, le=180.0)
    """Half-range of the angular-error log tiling, degrees."""
    angle_finest_deg: float = Field(6.0, gt=0.0, le=90.0)
    """Width of the central (finest) angular-error tile, degrees."""


class Learner(_Frozen):
    profile: Literal["full", "embedded"] = "full"
    """Tiling preset: full = 9x9 state x 7x7 action, embedded = 5x5 x 3x3."""
    alpha: float = Field(0.1, gt=0.0, le=1.0)
    """Step size for theta."""
    eta: float = Field(1.0, ge=0.0, le=100.0)
    """Relative step size of the secondary weights w (step alpha*eta)."""
    lam: float = Field(0.8, ge=0.0, le=1.0)
    """Trace decay lambda."""
    gamma: float = Field(0.95, ge=0.0, le=1.0)
    """Discount gamma (0 on episode ends)."""
    epsilon: float = Field(0.05, ge=0.0, le=1.0)
    """Exploration rate of the epsilon-greedy behaviour policy."""
    target: Literal["greedy", "epsilon-greedy"] = "greedy"
    """Target policy pi: greedy (Greedy-GQ) or epsilon-greedy with the same epsilon."""
    epsilon_final: float | None = Field(None, ge=0.0, le=1.0)
    """If set, epsilon falls linearly from `epsilon` to this over `epsilon_decay_steps` (None: constant)."""
    epsilon_decay_steps: int = Field(0, ge=0)
    """Length of the linear epsilon decay, env steps (applied at every log interval)."""

    def epsilon_at(self, step: int) -> float:
        """Exploration rate at env step `step`."""
        if self.epsilon_final is None or self.epsilon_decay_steps == 0:
            return self.epsilon if self.epsilon_final is None else (self.epsilon_final if step > 0 else self.epsilon)
        fraction = min(step / self.epsilon_decay_steps, 1.0)
        return self.epsilon + (self.epsilon_final - self.epsilon) * fraction


class Reward(_Frozen):
    optimal_cell: float = Field(1.0, ge=0.0)
    """Bonus while the state is in the optimal (central) tile."""
    distance: float = Field(1.0, ge=0.0)
    """Weight of |distance error| / distance_range."""
    angle: float = Field(0.5, ge=0.0)
    """Weight of |angular error| / angle range."""
    lost: float = Field(5.0, ge=0.0)
    """Penalty on the step a follower is declared lost."""
    collision: float = Field(5.0, ge=0.0)
    """Penalty on a step with a contact."""


class Run(_Frozen):
    steps: int = Field(100_000, ge=1, le=1_000_000_000)
    """Env steps to train."""
    seed: int = Field(0, ge=0)
    """Seed of every random generator in the run."""
    window: int = Field(100_000, ge=1)
    """Trailing window (steps) for the windowed metrics."""
    stabilisation_window: int = Field(10_000, ge=1)
    """Window (steps) of the 3x3 share whose staying >= 95 % defines the stabilisation step."""
    log_interval: int = Field(1_000, ge=1)
    """Steps between metric samples (curves, progress bar)."""
    record_interval: int = Field(200, ge=0)
    """Steps between rerun recording frames (0 = no recording)."""
    checkpoint_interval: int = Field(100_000, ge=0)
    """Steps between checkpoints (0 = only at the end)."""


    @model_validator(mode="after")
    def _intervals(self) -> Run:
        if self.checkpoint_interval % self.log_interval:
            raise ValueError(f"checkpoint_interval {self.checkpoint_interval} must be a multiple of log_interval {self.log_interval}")
        return self


class Scenario(_Frozen):
    name: str = "scenario"
    """Short name shown in logs and figures."""
    description: str = ""
    """Free text."""
    world: World = World()
    leader: Leader = Leader()
    followers: Followers = Followers()
    sensors: Sensors = Sensors()
    state: State = State()
    learner: Learner = Learner()
    reward: Reward = Reward()
    run: Run = Run()
    faults: Faults = Faults()
    """Fault and noise models for robustness tests (formation.faults), all off by default."""

    @model_validator(mode="after")
    def _faulty_followers_exist(self) -> Scenario:
        chosen = self.faults.followers
        if chosen is not None and max(chosen) > self.followers.count:
            raise ValueError(f"faults.followers lists follower {max(chosen)}, but followers.count is {self.followers.count}")
        return self

    @property
    def digest(self) -> str:
        """sha256 of the resolved scenario (canonical JSON), for provenance."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()

    def canonical_json(self) -> str:
        return json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))

    def profile(self):
        """The learner's tiling profile (formation.learners.Profile) with this scenario's state ranges."""
        from dataclasses import replace

        from formation.learners import PROFILES

        return replace(
            PROFILES[self.learner.profile],
            distance_half_range_m=self.state.distance_range,
            distance_finest_width_m=self.state.distance_finest,
            angle_half_range_rad=math.radians(self.state.angle_range_deg),
            angle_finest_width_rad=math.radians(self.state.angle_finest_deg),
        )

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A copy with dotted-key overrides applied (`{"run.steps": 10}`), re-validated."""
        data = self.model_dump(mode="python")
        for dotted, value in overrides.items():
            node = data
            *parents, leaf = dotted.split(".")
            for part in parents:
                node = node[part]
            node[leaf] = value
        return Scenario.model_validate(data)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; raises formation.yamlconfig.ConfigError."""
    return load_model(Scenario, path)
