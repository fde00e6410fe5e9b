"""The formation PettingZoo parallel environment: a leader on a line and N IR-sensing followers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from formation.env_kernels import follower_states_into, step_outcome_into
from formation.faults import Faults
from formation.learners.grid import GridCoder
from formation.learners.tilings import EdgeTiling, LogTiling
from formation.physics import epuck
from formation.physics.leader import Leader, LeaderConfig
from formation.physics.track import TRACKS, Track
from formation.physics.world import World, WorldConfig, line_up
from formation.scenario import Scenario, load_scenario
from formation.sensors.estimator import FRONT_SENSORS
from formation.sensors.floor import floor_readings
from formation.sensors.kernels import SensingKernels
from formation.sensors.noise import NoiseConfig, apply_noise


def _grid_edges(coder: GridCoder) -> tuple[np.ndarray, np.ndarray, int]:
    """(inner edges of the first tiling, of the second, size of the second): the grid index is
    `bisect_right(inner0, x0) * n1 + bisect_right(inner1, x1)`, the rule of edge-defined (log)
    tilings' `Tiling.index` (`env_kernels.grid_index`; tests/perf checks it against the coder)."""
    first, second = coder.first, coder.second
    if not (isinstance(first, (LogTiling, EdgeTiling)) and isinstance(second, (LogTiling, EdgeTiling))):
        raise ValueError("the state grid must be made of edge-defined (log) tilings")
    return np.ascontiguousarray(first.edges[1:-1]), np.ascontiguousarray(second.edges[1:-1]), second.n


def make_track(scenario: Scenario) -> Track:
    """The scenario's track (a small explicit map from YAML names, CONVENTIONS §7)."""
    track = scenario.world.track
    if track.kind == "circle":
        return TRACKS["circle"](radius=track.radius)
    return TRACKS["ellipse"](semi_x=track.radius, semi_y=track.minor_radius)


class FormationEnv(ParallelEnv):
    """Leader-follower line formation of e-pucks (poster: Knopp et al., TU München).

    ## Description
    A leader drives along a closed dark line (a 0.5 m circle by default) like a noisy line
    follower: it steers from its 3 floor sensors and varies its speed randomly within bounds.
    Followers `follower_1 … follower_N` stand in a line; follower i keeps the robot in front of it
    (robot i−1, robot 0 = leader) within a distance band, using only its 8 IR proximity cones.
    Physics: Pymunk 7, SI units (formation.physics). One `step` = one control period (`world.dt`).

    ## Agents
    `follower_1 … follower_N` (N = `followers.count`); the leader is part of the environment.

    ## Observation space
    `Box(0, range_m, (8,), float32)`: the IR readings of the follower, one per sensor.

    | index | meaning | unit | range |
    |---|---|---|---|
    | 0 | ps0, bearing −17° (front right) | m from the body surface | [0, range_m] |
    | 1 | ps1, −49° | m | [0, range_m] |
    | 2 | ps2, −90° (right) | m | [0, range_m] |
    | 3 | ps3, −153° (back right) | m | [0, range_m] |
    | 4 | ps4, +153° (back left) | m | [0, range_m] |
    | 5 | ps5, +90° (left) | m | [0, range_m] |
    | 6 | ps6, +49° | m | [0, range_m] |
    | 7 | ps7, +17° (front left) | m | [0, range_m] |

    A reading is the distance to the nearest robot or wall inside the sensor's cone;
    `range_m` (0.15 m by default) means nothing is sensed.

    ## Action space
    `Box(−1, 1, (2,), float32)`: (left, right) wheel speeds as fractions of the e-puck's
    maximum 0.128 m/s (1000 steps/s).

    ## Rewards
    `formation.rewards.follower_reward` (computed by its scalar twin `reward_of` in
    `formation.env_kernels`) with the scenario's `reward` weights: a bonus in the
    optimal state tile, minus the normalised |distance error| and |angular error|, minus a
    penalty on the step a follower is declared lost or has a contact. The reward is computed
    from the **ground-truth** errors whatever the state source: IR cones also see walls and
    other robots, and a reward from the IR estimate pays a follower for hugging a wall.

    ## State of a follower (for the learner, in `infos[agent]["state"]`)
    (distance error m, angular error rad): from the IR estimate (`state.source: sensors`) or
    from absolute coordinates (`absolute`). While the predecessor is not sensed, the
    sensor-based state is (distance_range, last sensed angular error): "far, where last seen".

    ## Starting state
    Leader on the track at a random arc position; followers behind it along the track at the
    optimal distance (middle of the band), all at rest.

    ## Episode end
    PettingZoo episode: never terminates; truncates after `max_cycles` steps if set.
    A follower's *learning* episode ends (`infos[agent]["episode_end"]`) when it is declared lost
    (predecessor out of reach of its front cones, from ground truth: centre distance above
    2·radius + range_m or bearing beyond ±(90° + aperture/2), for `followers.lost_after_s`) or touches something (a contact between
    two robots is charged to the rear one): it is re-placed behind its predecessor and the run
    goes on. The learner treats that step as terminal (γ = 0) and resets its traces.

    ## Infos (per follower)
    `state`, `distance_error`, `angular_error` (ground truth), `estimated_distance_error`,
    `estimated_angular_error`, `sensed` (the front IR cones see something), `lost` (predecessor
    out of reach now), `declared_lost`,
    `collided`, `episode_end`, `in_band` (true distance inside the band).

    ## Arguments
    `scenario` (a `Scenario`, a YAML path, or None for the defaults), `render_mode`
    (None or "rgb_array"), `max_cycles` (None = no truncation).

    ## Version history
    v0: first version.
    """

    metadata = {"name": "formation_line_v0", "render_modes": ["rgb_array"], "render_fps": 20, "is_parallelizable": True}

    def __init__(self, scenario: Scenario | str | Path | None = None, render_mode: str | None = None, max_cycles: int | None = None):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if scenario is None:
            scenario = Scenario()
        elif not isinstance(scenario, Scenario):
            scenario = load_scenario(scenario)
        self.scenario = scenario
        self.render_mode = render_mode
        self.max_cycles = max_cycles
        sc = scenario
        self.n_followers = sc.followers.count
        self.possible_agents = [f"follower_{i}" for i in range(1, self.n_followers + 1)]
        self.agents: list[str] = []
        self.track = make_track(sc)
        self.world_config = WorldConfig(control_period_s=sc.world.dt, substeps=sc.world.substeps, arena_side_m=sc.world.arena_side)
        self.leader_config = LeaderConfig(min_speed_m_s=sc.leader.speed_min, max_speed_m_s=sc.leader.speed_max, control_period_s=sc.world.dt)
        noise = sc.sensors.noise
        self.noise_config = NoiseConfig(distance_sigma_m=noise.sigma_m, ambient_offset=noise.ambient_offset, ambient_sigma=noise.ambient_sigma)
        self.profile = sc.profile()
        self._coder = self.profile.state_coder()
        self._grid = _grid_edges(self._coder)
        self._optimal_state = (self.profile.n_distance // 2) * self.profile.n_angle + self.profile.n_angle // 2
        self.range_m = sc.sensors.range_m
        self.aperture_rad = sc.sensors.aperture_rad
        self.optimal_distance = sc.followers.optimal_distance
        self.band = sc.followers.distance_band
        self.lost_after_steps = max(1, math.ceil(sc.followers.lost_after_s / sc.world.dt - 1e-9))
        self.distance_range = sc.state.distance_range
        self.angle_range = math.radians(sc.state.angle_range_deg)
        self._field_of_view = math.pi / 2 + self.aperture_rad / 2
        self._kernels = SensingKernels(
            body_radius=epuck.BODY_RADIUS_M, bearings=epuck.IR_BEARINGS_RAD,
            range_m=self.range_m, aperture_rad=self.aperture_rad, optimal_distance=self.optimal_distance,
            use=FRONT_SENSORS,
        )
        self._obs_space = spaces.Box(0.0, self.range_m, (8,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._obs_spaces = {agent: self._obs_space for agent in self.possible_agents}
        self._act_spaces = {agent: self._act_space for agent in self.possible_agents}
        self._actions = np.zeros((self.n_followers + 1, 2))
        self._follower_actions = np.zeros((self.n_followers, 2))
        self._no_collisions = np.zeros(self.n_followers, bool)
        self._no_collisions.flags.writeable = False
        self._reach = 2 * epuck.BODY_RADIUS_M + self.range_m
        self._absolute_state = sc.state.source == "absolute"
        self._line_width = sc.world.track.line_width
        self._rng = np.random.default_rng()
        self.faults = Faults.from_scenario(sc)
        self.world: World | None = None

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.agents = self.possible_agents[:]
        self.cycles = 0
        n = self.n_followers + 1
        s0 = float(self._rng.uniform(0.0, self.track.length))
        poses = line_up(self.track, n, spacing=self.optimal_distance, s0=s0)
        self.world = World(n, self.world_config, poses)
        self.leader = Leader(self.leader_config)
        self.leader.reset(self._rng)
        self.faults.reset()
        self._unseen = np.zeros(self.n_followers, np.int64)
        self._last_angle = np.zeros(self.n_followers)
        self._sense(self.world.poses())
        self.declared_lost = np.zeros(self.n_followers, bool)
        self.collided = np.zeros(self.n_followers, bool)
        self.episode_end = np.zeros(self.n_followers, bool)
        self.reward = np.zeros(self.n_followers)
        return self._observations(), self._infos()

    # ------------------------------------------------------------------ step
    def step(self, actions: dict[str, np.ndarray]):
        if self.world is None:
            raise RuntimeError("call reset() before step()")
        # every agent's command as one (N, 2) array (missing agents stop), then the shared array step
        followers = self._follower_actions
        for i, agent in enumerate(self.possible_agents):
            action = actions.get(agent)
            followers[i] = (0.0, 0.0) if action is None else action
        self.step_arrays(followers)
        truncate = self.max_cycles is not None and self.cycles >= self.max_cycles
        observations = self._observations()
        rewards = {agent: float(self.reward[i]) for i, agent in enumerate(self.agents)}
        terminations = {agent: False for agent in self.agents}
        truncations = {agent: truncate for agent in self.agents}
        infos = self._infos()
        if truncate:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def step_arrays(self, actions: np.ndarray) -> None:
        """The array fast path of `step` (which calls it): one control period, no dicts built.

        `actions` is (n_followers, 2): row i is follower_{i+1}'s (left, right) wheel speed as a
        fraction of the maximum (clipped to [-1, 1]). The results are left in the attributes
        `reward`, `episode_end`, `declared_lost`, `collided`, `state`, `state_index`,
        `true_errors`, `true_index`, `in_band`, `readings`, `poses`. `step` builds its PettingZoo
        dicts from exactly these, so both paths are the same code.
        """
        world = self.world
        if world is None:
            raise RuntimeError("call reset() before step()")
        # 1. every follower's command, and the leader's line-following command
        commands = self._actions
        np.clip(actions, -1.0, 1.0, out=commands[1:])
        commands[1:] *= epuck.MAX_WHEEL_SPEED_M_S
        commands[0] = self.leader.command(floor_readings(self.track, self.poses[:1], line_width=self._line_width)[0], self._rng)
        commands = self.faults.distort_wheels(commands, self._rng)
        world.set_wheel_speeds(commands)
        # 2. physics on a fixed tick
        contacts = world.step()
        # 3. sense
        self._sense(world.poses())
        # 4. lost, collisions, re-placement, reward
        n = self.n_followers
        self.declared_lost = np.empty(n, bool)
        self.episode_end = np.empty(n, bool)
        self.reward = np.empty(n)
        self.collided = self._blame(contacts) if contacts.any else self._no_collisions
        w = self.scenario.reward
        any_end = step_outcome_into(
            self.lost, self._unseen, self.lost_after_steps, self.collided, self.true_errors, self._true_index,
            self._optimal_state, w.optimal_cell, w.distance, w.angle, w.lost, w.collision,
            self.distance_range, self.angle_range, self.declared_lost, self.episode_end, self.reward,
        )
        if any_end:
            self._replace(np.flatnonzero(self.episode_end))
        self.cycles += 1

    # ------------------------------------------------------------------ pieces
    def _sense(self, poses: np.ndarray) -> None:
        """IR scan of all robots, both error measures, and the learner's state (with its grid index)."""
        self.poses = poses
        kernels = self._kernels
        distances = kernels.scan(poses, self.world.walls)
        distances = self.faults.distort_readings(distances, self._rng)
        if self.noise_config.enabled:
            distances = apply_noise(distances, self.noise_config, self._rng, range_m=self.range_m)
        self.readings = distances
        self.true_errors = truth = kernels.absolute_errors(poses)
        # the robot's own estimator (embedded.estimator), compiled: columns distance error,
        # angular error, lost (tests/sensors/test_sensor_kernels.py holds it to embedded/)
        estimates = kernels.estimate(distances[1:])
        self.estimated_errors = estimates[:, :2]
        n = self.n_followers
        self.state = np.empty((n, 2))
        state_index = np.empty(n, np.int64)
        self._true_index = true_index = np.empty(n, np.int64)
        self.lost = np.empty(n, bool)
        self.sensed = np.empty(n, bool)
        self.in_band = np.empty(n, bool)
        inner0, inner1, n1 = self._grid
        ok = follower_states_into(
            truth, estimates, self._last_angle, self.optimal_distance, self._reach, self._field_of_view,
            self.band[0], self.band[1], self.distance_range, self._absolute_state, inner0, inner1, n1,
            self.state, state_index, true_index, self.lost, self.sensed, self.in_band,
        )
        if not ok:
            raise ValueError("tiling input is NaN")
        self.state_index = state_index.tolist()  # plain ints: what the learners index with
        self.true_index = true_index.tolist()

    def _blame(self, contacts) -> np.ndarray:
        """Followers charged with a contact: walls, and the rear robot of every touching pair."""
        collided = np.array(contacts.wall[1:], dtype=bool)
        for _, rear in contacts.pairs:
            if rear >= 1:
                collided[rear - 1] = True
        return collided

    def _replace(self, followers: np.ndarray) -> None:
        """Re-place followers behind their predecessor (and any follower they would overlap), then sense."""
        self._place_behind(followers)
        self._sense(self.world.poses())

    def _place_behind(self, followers: np.ndarray) -> None:
        """The re-placement of `_replace` (episode ends and lost counters of the moved followers too)."""
        world = self.world
        poses = world.poses()
        pending = set(int(i) + 1 for i in followers)
        robot = 1
        while robot <= self.n_followers:
            if robot in pending:
                x, y, heading = poses[robot - 1]
                pose = np.array([x - self.optimal_distance * math.cos(heading), y - self.optimal_distance * math.sin(heading), heading])
                half = self.scenario.world.arena_side / 2 - 1.5 * epuck.BODY_RADIUS_M
                pose[:2] = np.clip(pose[:2], -half, half)
                world.place(robot, pose)
                poses[robot] = pose
                gaps = np.hypot(*(poses[:, :2] - pose[:2]).T)
                for other in np.flatnonzero(gaps < 2.2 * epuck.BODY_RADIUS_M):
                    if other > robot:
                        pending.add(int(other))
                self.episode_end[robot - 1] = True
                self._unseen[robot - 1] = 0
            robot += 1

    def _observations(self) -> dict[str, np.ndarray]:
        obs = np.minimum(self.readings[1:], self.range_m).astype(np.float32)
        return {agent: obs[i] for i, agent in enumerate(self.agents)}

    def _infos(self) -> dict[str, dict]:
        infos = {}
        for i, agent in enumerate(self.agents):
            infos[agent] = {
                "state": (float(self.state[i, 0]), float(self.state[i, 1])),
                "distance_error": float(self.true_errors[i, 0]),
                "angular_error": float(self.true_errors[i, 1]),
                "estimated_distance_error": float(self.estimated_errors[i, 0]),
                "estimated_angular_error": float(self.estimated_errors[i, 1]),
                "sensed": bool(self.sensed[i]),
                "lost": bool(self.lost[i]),
                "declared_lost": bool(self.declared_lost[i]),
                "collided": bool(self.collided[i]),
                "episode_end": bool(self.episode_end[i]),
                "in_band": bool(self.in_band[i]),
            }
        return infos

    # ------------------------------------------------------------------ checkpoints
    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """(JSON-able scalars, plain arrays) from which `set_state` rebuilds this env exactly."""
        scalars = {
            "rng": self._rng.bit_generator.state, "cycles": self.cycles,
            "leader": self.leader.get_state(),
        }
        arrays = {"poses": self.world.poses(), "unseen": self._unseen, "last_angle": self._last_angle}
        return scalars, arrays

    def set_state(self, scalars: dict, arrays: dict[str, np.ndarray]) -> None:
        """Rebuild the world from saved poses (at rest: the Space is new) and restore every counter."""
        self.agents = self.possible_agents[:]
        self.world = World(self.n_followers + 1, self.world_config, arrays["poses"])
        self.leader = Leader(self.leader_config)
        self.leader.set_state(scalars["leader"])
        self._rng = np.random.default_rng()
        self._rng.bit_generator.state = scalars["rng"]
        self.cycles = int(scalars["cycles"])
        self._unseen = arrays["unseen"].astype(np.int64).copy()
        self._last_angle = arrays["last_angle"].astype(float).copy()
        self._sense(self.world.poses())

    # ------------------------------------------------------------------ render
    def render(self):
        if self.render_mode is None:
            return None
        from formation.render import draw_frame

        return draw_frame(
            self.world.poses(), self.track.polyline(256), self.scenario.world.arena_side,
            self.readings, aperture_rad=self.aperture_rad, range_m=self.range_m,
        )

    def close(self) -> None:
        self.world = None


def parallel_env(scenario: Scenario | str | Path | None = None, render_mode: str | None = None, max_cycles: int | None = None) -> FormationEnv:
    """Factory in PettingZoo style: `formation.env.parallel_env(scenario=..., render_mode=None)`."""
    return FormationEnv(scenario=scenario, render_mode=render_mode, max_cycles=max_cycles)
