"""The training loop's compiled step: a whole env + learning step in three kernel calls.

`Trainer.train` (with `fast=True`, the default) steps through `FusedLoop` whenever the scenario
allows it (`FusedLoop.unsupported` gives the reason when it does not, and the Trainer then uses
`env.step_arrays` + `GQAgent.act_index` / `learn_index`). One step:

1. `_before_physics`: every follower's ε-greedy action (`learners.kernels.act_all`), the leader's
   floor readings and line-following command (`leader.leader_wheels`), all wheel commands;
2. `World.set_wheel_speeds` + `World.step` (Pymunk), contacts → the followers charged (Python);
3. `_sense`: poses, IR scan, estimator, states, lost counters, episode ends and rewards, into
   the env's arrays in place; an episode end calls `FormationEnv._replace` (Python, rare);
4. `learners.kernels.learn_all` (every follower's GQ(λ) update) and `metrics.record_row`.

Every number is the one the modular path computes: the kernels are the ones the env, the leader,
the agents and the metrics call themselves (tests/perf/test_fused.py runs both paths side by side
and compares θ, traces, poses, metrics and checkpoints bit for bit).

Random numbers: the leader's normal is drawn from the env's generator every step, as
`Leader.command` does; the trainer's uniforms are drawn ahead in blocks (`UniformBlock`) and
`sync` puts the generator back where one `rng.random()` per use would have left it, before
anything else sees it (checkpoints, the end of `train`).

While a `FusedLoop` runs, the env's per-step arrays (`reward`, `poses`, `readings`, ...) are
updated in place instead of being replaced every step, and `env.state_index` / `true_index` (lists)
are only refreshed by `sync`.
"""

from __future__ import annotations

import os

import numpy as np

from formation.env_kernels import follower_states_into, step_outcome_into
from formation.jit import kernel
from formation.learners.kernels import act_all, learn_all
from formation.metrics import record_row
from formation.physics.epuck import FLOOR_SENSOR_FORWARD_M, FLOOR_SENSOR_LATERAL_M, MAX_WHEEL_SPEED_M_S
from formation.physics.leader import leader_wheels
from formation.physics.track import Circle, circle_offsets_into
from formation.sensors.floor import DEFAULT_SPOT_SCALE_M, _points_into, _profile_into
from formation.sensors.kernels import absolute_errors_into, estimate_into, scan_into

UNIFORM_BLOCK = 4096
"""Uniforms drawn ahead per block."""


class UniformBlock:
    """Uniform draws of a PCG64 generator taken ahead in blocks; `values[position[0]]` is the next.

    `sync` sets the generator to the state it would have after one `rng.random()` per value used
    (PCG64 makes one 64-bit draw per double, and `advance` skips draws exactly).
    """

    def __init__(self, rng: np.random.Generator, size: int = UNIFORM_BLOCK) -> None:
        if not isinstance(rng.bit_generator, np.random.PCG64):
            raise ValueError(f"UniformBlock needs a PCG64 generator, got {type(rng.bit_generator).__name__}")
        self.rng = rng
        self.size = size
        self.position = np.zeros(1, np.int64)
        self._fill()

    def _fill(self) -> None:
        self._start = self.rng.bit_generator.state
        self.values = self.rng.random(self.size)
        self.position[0] = 0

    def reserve(self, n: int) -> None:
        """Make sure n more values are available."""
        if self.position[0] + n > self.size:
            self.sync()
            self._fill()

    def sync(self) -> None:
        """Put the generator just after the values used so far (idempotent)."""
        generator = self.rng.bit_generator
        generator.state = self._start
        generator.advance(int(self.position[0]))


class FusedLoop:
    """One trainer's env, agents and metrics stepped by compiled kernels; build, `step`, `sync`.

    Build a new one after anything replaces the env's world or the learners' arrays (a
    checkpoint reload does both).
    """

    @staticmethod
    def unsupported(trainer) -> str | None:
        """Why `trainer` cannot use the fused step, or None when it can."""
        env = trainer.env
        if os.environ.get("FORMATION_FUSED", "1") == "0":
            return "FORMATION_FUSED=0"
        if env.faults.enabled:
            return "faults are injected"
        if env.noise_config.enabled:
            return "sensor noise is on"
        if type(env.track) is not Circle:
            return f"the track is a {type(env.track).__name__}, not a circle"
        if env.world is None:
            return "the env has not been reset"
        agents = list(trainer.agents.values())
        first = agents[0]
        for agent in agents[1:]:
            same = (agent.config == first.config and agent.profile == first.profile
                    and agent.learner.alpha == first.learner.alpha and agent.learner.eta == first.learner.eta
                    and agent.learner.trace_threshold == first.learner.trace_threshold)
            if not same:
                return "the agents differ in their settings"
        if not isinstance(trainer.rng.bit_generator, np.random.PCG64):
            return "the trainer's generator is not PCG64"
        return None

    def __init__(self, trainer, actions_norm: np.ndarray) -> None:
        reason = self.unsupported(trainer)
        if reason is not None:
            raise ValueError(f"the fused step does not apply: {reason}")
        self.trainer = trainer
        self.env = env = trainer.env
        self.agents = agents = list(trainer.agents.values())
        n, n_features = len(agents), agents[0].learner.n_features
        # the learners' storage, stacked: row i is agent i's (GQLambda.move_into)
        self.theta, self.w, self.e = np.empty((n, n_features)), np.empty((n, n_features)), np.empty((n, n_features))
        self.order, self.n_active = np.empty((n, n_features), np.int64), np.empty((n, 1), np.int64)
        for i, agent in enumerate(agents):
            agent.learner.move_into(self.theta[i], self.w[i], self.e[i], self.order[i], self.n_active[i])
        self.n_actions = agents[0].n_actions
        self.ties = np.empty(self.n_actions, np.int64)
        self.actions_norm = np.ascontiguousarray(actions_norm, dtype=np.float64)
        self.chosen = np.zeros(n, np.int64)
        self.uniforms = UniformBlock(trainer.rng)
        # the leader and its floor sensors
        leader = env.leader
        self.leader_state = np.array([leader.speed_m_s, leader._last_side])
        self.leader_constants = leader.constants
        track = env.track
        self.floor = np.array([track.radius, track.centre[0], track.centre[1], FLOOR_SENSOR_FORWARD_M,
                               env._line_width, DEFAULT_SPOT_SCALE_M])
        self.lateral = np.array(FLOOR_SENSOR_LATERAL_M, dtype=np.float64)
        self.floor_scratch = np.empty((3, 2)), np.empty(3), np.empty(3)
        self.commands = np.zeros((n + 1, 2))
        # the env's per-step arrays, owned here and updated in place
        self.poses = np.array(env.poses, dtype=np.float64)
        self.readings = np.array(env.readings, dtype=np.float64)
        self.truth = np.array(env.true_errors, dtype=np.float64)
        self.estimates = np.zeros((n, 3))
        self.estimates[:, :2] = env.estimated_errors
        self.state = np.array(env.state, dtype=np.float64)
        self.state_index = np.array(env.state_index, np.int64)
        self.true_index = np.array(env._true_index, np.int64)
        self.prev_state, self.prev_true = self.state_index.copy(), self.true_index.copy()
        self.lost, self.sensed, self.in_band = (np.array(a, dtype=bool) for a in (env.lost, env.sensed, env.in_band))
        self.declared_lost, self.episode_end = np.array(env.declared_lost, bool), np.array(env.episode_end, bool)
        self.collided = np.array(env.collided, bool)
        self.reward = np.array(env.reward, dtype=np.float64)
        self._bind_env()
        kernels = env._kernels
        inner0, inner1, n1 = env._grid
        w = env.scenario.reward
        self._sense_constants = (
            kernels.body_radius, kernels.cos_b, kernels.sin_b, kernels.range_m, kernels.cos_half, kernels.sin_half,
            kernels.sensors, kernels.use, kernels.pairs, kernels.optimal_distance,
            env._reach, env._field_of_view, float(env.band[0]), float(env.band[1]), float(env.distance_range),
            env._absolute_state, inner0, inner1, n1, env.lost_after_steps, env._optimal_state,
            float(w.optimal_cell), float(w.distance), float(w.angle), float(w.lost), float(w.collision),
            float(env.angle_range),
        )

    def _bind_env(self) -> None:
        env = self.env
        env.poses, env.readings, env.true_errors = self.poses, self.readings, self.truth
        env.estimated_errors, env.state, env._true_index = self.estimates[:, :2], self.state, self.true_index
        env.lost, env.sensed, env.in_band = self.lost, self.sensed, self.in_band
        env.declared_lost, env.episode_end, env.collided, env.reward = (
            self.declared_lost, self.episode_end, self.collided, self.reward)

    def step(self) -> None:
        """One env step with learning and the metrics row (what `Trainer.train`'s fast path does)."""
        env, world, config = self.env, self.env.world, self.agents[0].config
        uniforms = self.uniforms
        uniforms.reserve(2 * self.chosen.shape[0])
        points, offsets, floor_readings = self.floor_scratch
        _before_physics(
            self.theta, self.state_index, self.n_actions, config.epsilon, uniforms.values, uniforms.position,
            self.ties, self.chosen, self.actions_norm, MAX_WHEEL_SPEED_M_S, self.commands, self.poses,
            self.floor, self.lateral, points, offsets, floor_readings, self.leader_state,
            float(env._rng.standard_normal()), self.leader_constants,
        )
        world.set_wheel_speeds(self.commands)
        contacts = world.step()
        if contacts.any:
            self.collided[...] = env._blame(contacts)
        else:
            self.collided.fill(False)
        world.poses_into(self.poses)
        outcome = _sense(
            self.poses, world.walls, self.readings, self.estimates, self.truth, env._last_angle, self.state,
            self.state_index, self.true_index, self.prev_state, self.prev_true, self.lost, self.sensed,
            self.in_band, env._unseen, self.collided, self.declared_lost, self.episode_end, self.reward,
            self._sense_constants,
        )
        if outcome < 0:
            raise ValueError("tiling input is NaN")
        if outcome:
            self._replace()
        learner = self.agents[0].learner
        failed = learn_all(
            self.theta, self.w, self.e, self.order, self.n_active, self.prev_state, self.chosen, self.reward,
            self.state_index, self.episode_end, self.n_actions, learner.alpha, learner.eta, config.lam,
            config.gamma, config.epsilon, config.target_epsilon, learner.trace_threshold, self.ties,
        )
        if failed >= 0:
            raise ValueError(f"action {self.chosen[failed]} has behaviour probability 0 in state {self.prev_state[failed]}")
        metrics = self.trainer.metrics
        buffers = metrics.record_buffers()
        if buffers is None:
            truth = np.abs(self.truth)
            metrics.record(self.prev_state, self.prev_true, self.in_band, self.reward, truth[:, 0], truth[:, 1],
                           self.declared_lost, self.collided, self.poses[:, 2])
        else:
            record_row(metrics.row, self.prev_state, self.prev_true, self.in_band, self.reward, self.truth,
                       self.declared_lost, self.collided, self.poses, *buffers)
            metrics.advance()
        env.cycles += 1

    def _replace(self) -> None:
        """`FormationEnv._replace` (it senses into new arrays), then its results back into ours."""
        env = self.env
        env._replace(np.flatnonzero(self.episode_end))
        for name, mine in (("poses", self.poses), ("readings", self.readings), ("true_errors", self.truth),
                           ("state", self.state), ("lost", self.lost), ("sensed", self.sensed),
                           ("in_band", self.in_band), ("_true_index", self.true_index)):
            mine[...] = getattr(env, name)
        self.estimates[:, :2] = env.estimated_errors
        self.state_index[...] = env.state_index
        self._bind_env()

    def sync(self) -> None:
        """Bring everything outside the kernels up to date: the trainer's generator, the env's and
        the trainer's state index lists, the leader's memory."""
        self.uniforms.sync()
        env, trainer = self.env, self.trainer
        env.state_index = self.state_index.tolist()
        env.true_index = self.true_index.tolist()
        trainer.state_index, trainer.true_index = env.state_index, env.true_index
        env.leader.speed_m_s, env.leader._last_side = float(self.leader_state[0]), float(self.leader_state[1])


@kernel
def _before_physics(theta, states, n_actions, epsilon, uniforms, position, ties, chosen, actions_norm,
                    max_wheel, commands, poses, floor, lateral, points, offsets, readings, leader_state,
                    normal, leader_constants):
    """Actions of all followers, their wheel commands (rows 1..), the leader's (row 0)."""
    act_all(theta, states, n_actions, epsilon, uniforms, position, ties, chosen)
    for i in range(chosen.shape[0]):
        for k in range(2):  # np.clip(action, -1, 1) * the wheel limit, as step_arrays
            commands[i + 1, k] = min(max(actions_norm[chosen[i], k], -1.0), 1.0) * max_wheel
    # floor_readings(track, poses[:1]) for a circle: floor = radius, centre x, y, forward, line width, spot
    _points_into(poses[:1], floor[3], lateral, points)
    circle_offsets_into(points, floor[0], floor[1], floor[2], offsets)
    _profile_into(offsets, floor[4], floor[5], readings)
    v_left, v_right, speed, side = leader_wheels(leader_state[0], leader_state[1], readings[0], readings[1],
                                                 readings[2], normal, leader_constants)
    commands[0, 0], commands[0, 1] = v_left, v_right
    leader_state[0], leader_state[1] = speed, side


@kernel
def _sense(poses, walls, readings, estimates, truth, last_angle, state, state_index, true_index, prev_state,
           prev_true, lost, sensed, in_band, unseen, collided, declared_lost, episode_end, reward, constants):
    """`FormationEnv._sense` + the outcome part of `step_arrays`, in place; the previous state and
    true indices are kept in prev_*. Returns -1 on a NaN grid input, 1 when an episode ended, else 0."""
    (body_radius, cos_b, sin_b, range_m, cos_half, sin_half, sensors, use, pairs, optimal_distance,
     reach, field_of_view, band_lo, band_hi, distance_range, absolute, inner0, inner1, n1, lost_after_steps,
     optimal_state, w_cell, w_distance, w_angle, w_lost, w_collision, angle_range) = constants
    prev_state[:] = state_index
    prev_true[:] = true_index
    scan_into(poses, walls, body_radius, cos_b, sin_b, range_m, cos_half, sin_half, readings)
    absolute_errors_into(poses, optimal_distance, truth)
    estimate_into(readings[1:], sensors, use, pairs, body_radius, cos_half, optimal_distance, estimates)
    if not follower_states_into(truth, estimates, last_angle, optimal_distance, reach, field_of_view, band_lo,
                                band_hi, distance_range, absolute, inner0, inner1, n1, state, state_index,
                                true_index, lost, sensed, in_band):
        return -1
    ended = step_outcome_into(lost, unseen, lost_after_steps, collided, truth, true_index, optimal_state, w_cell,
                              w_distance, w_angle, w_lost, w_collision, distance_range, angle_range,
                              declared_lost, episode_end, reward)
    return 1 if ended else 0

