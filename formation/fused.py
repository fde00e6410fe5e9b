"""The training loop's compiled step: two kernel calls around the physics.

`Trainer.train` (with `fast=True`, the default) steps through `FusedLoop` whenever the scenario
allows it (`FusedLoop.unsupported` gives the reason when it does not, and the Trainer then uses
`env.step_arrays` + `GQAgent.act_index` / `learn_index`). One step (`FusedLoop.step`):

1. `before_physics` → `_before_physics`: every follower's ε-greedy action (`learners.kernels.act_all`),
   the leader's floor readings and line-following command (`leader.leader_wheels`), all wheel commands;
2. `physics`: `World.set_wheel_speeds` + `World.step` (Pymunk), contacts → the followers charged;
3. `after_physics` → `_after_physics`: poses, IR scan, estimator, states, lost counters, episode
   ends and rewards into the env's arrays in place (`_sense`), then every follower's GQ(λ) update
   (`learn_all`) and the metrics row (`metrics.record_row`) (`_learn_and_record`). An episode end
   returns to Python first: the re-placement (`FormationEnv._place_behind`), `_resense`, then
   `_learn_and_record` (`_finish_step`).

Every number is the one the modular path computes: the kernels are the ones the env, the leader,
the agents and the metrics call themselves (tests/perf/test_fused.py runs both paths side by side
and compares θ, traces, poses, metrics and checkpoints bit for bit).

Random numbers: the trainer's uniforms (ε-greedy) and the env's normals (the leader's speed)
are drawn ahead in blocks (`DrawBlock`), and `sync` puts both generators where one scalar draw
per use would have left them, before anything else sees them (checkpoints, the end of `train`).

While a `FusedLoop` runs, the env's per-step arrays (`reward`, `poses`, `readings`, ...) are
updated in place instead of being replaced every step, and `env.state_index` / `true_index` (lists)
are only refreshed by `sync`.
"""

from __future__ import annotations

import os

import numpy as np

from formation.env_kernels import follower_states_into, step_outcome_into
from formation.jit import kernel
from formation.learners.kernels import act_all, learn_all, scratch_floats, scratch_ints
from formation.metrics import record_row
from formation.physics.world import _poses_into
from formation.physics.epuck import FLOOR_SENSOR_FORWARD_M, FLOOR_SENSOR_LATERAL_M, MAX_WHEEL_SPEED_M_S
from formation.physics.leader import leader_wheels
from formation.physics.track import Circle, circle_offsets_into
from formation.sensors.floor import DEFAULT_SPOT_SCALE_M, _points_into, _profile_into
from formation.sensors.kernels import absolute_errors_into, estimate_into, scan_into

DRAW_BLOCK = 4096
"""Random draws taken ahead per block."""


class DrawBlock:
    """Draws of one generator method (`random`, `standard_normal`) taken ahead in blocks:
    `values[position[0]]` is the next one a kernel may use.

    `sync` sets the generator to the state it would have after one scalar call per value used:
    it goes back to the state before the block and draws that many values again (numpy's
    generators give an array draw the same values, and leave the same state, as that many
    scalar draws; tests/perf/test_fused.py checks it).
    """

    def __init__(self, rng: np.random.Generator, method: str, size: int = DRAW_BLOCK) -> None:
        self.rng = rng
        self.method = getattr(rng, method)
        self.size = size
        self.position = np.zeros(1, np.int64)
        self._fill()

    def _fill(self) -> None:
        self._start = self.rng.bit_generator.state
        self.values = self.method(self.size)
        self.position[0] = 0

    def reserve(self, n: int) -> None:
        """Make sure n more values are available."""
        if self.position[0] + n > self.size:
            self.sync()
            self._fill()

    def sync(self) -> None:
        """Put the generator just after the values used so far (idempotent)."""
        self.rng.bit_generator.state = self._start
        if self.position[0]:
            self.method(int(self.position[0]))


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
        self.ties, self.values = scratch_ints(self.n_actions), scratch_floats(self.n_actions)
        self.actions_norm = np.ascontiguousarray(actions_norm, dtype=np.float64)
        self.chosen = np.zeros(n, np.int64)
        self.uniforms = DrawBlock(trainer.rng, "random")
        self.normals = DrawBlock(env._rng, "standard_normal")
        self._draws_per_step = 2 * n  # at most two uniforms per agent and step
        self.learner = agents[0].learner  # alpha, eta, threshold (the same for all: `unsupported`)
        # the leader and its floor sensors
        leader = env.leader
        self.leader_state = np.array([leader.speed_m_s, leader._last_side])
        self.leader_constants = leader.constants
        track = env.track
        self.floor = np.array([track.radius, track.centre[0], track.centre[1], FLOOR_SENSOR_FORWARD_M,
                               env._line_width, DEFAULT_SPOT_SCALE_M])
        self.lateral = np.array(FLOOR_SENSOR_LATERAL_M, dtype=np.float64)
        self.floor_scratch = np.empty((3, 4))  # per floor sensor: x, y, lateral offset, reading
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
        metrics = trainer.metrics
        # stand-ins for the metrics buffers while `MetricsTracker.record` still runs (first two steps)
        self._no_buffers = (metrics.state[:1], metrics.true_state[:1], metrics.in_band[:1], metrics.reward[:1],
                            metrics.abs_distance[:1], metrics.abs_angle[:1], np.zeros_like(metrics.losses),
                            np.zeros_like(metrics.collisions), np.zeros(n + 1), np.zeros(n + 1), np.zeros(n + 1))
        self._sense_floats, self._sense_ints = _pack_sensing(env)

    def _bind_env(self) -> None:
        env = self.env
        env.poses, env.readings, env.true_errors = self.poses, self.readings, self.truth
        env.estimated_errors, env.state, env._true_index = self.estimates[:, :2], self.state, self.true_index
        env.lost, env.sensed, env.in_band = self.lost, self.sensed, self.in_band
        env.declared_lost, env.episode_end, env.collided, env.reward = (
            self.declared_lost, self.episode_end, self.collided, self.reward)

    def step(self) -> None:
        """One env step with learning and the metrics row (what `Trainer.train`'s fast path does)."""
        self.before_physics()
        self.physics()
        self.after_physics()
        self.env.cycles += 1

    def run(self, steps: int) -> None:
        """`step` that many times."""
        step = self.step
        for _ in range(steps):
            step()

    def before_physics(self) -> None:
        """Every follower's action, the leader's command, all wheel commands (`_before_physics`)."""
        uniforms, normals = self.uniforms, self.normals
        if uniforms.position[0] > uniforms.size - self._draws_per_step:
            uniforms.reserve(self._draws_per_step)
        if normals.position[0] == normals.size:
            normals.reserve(1)
        _before_physics(
            self.theta, self.state_index, self.n_actions, self.agents[0].config.epsilon, uniforms.values,
            uniforms.position, self.ties, self.chosen, self.actions_norm, MAX_WHEEL_SPEED_M_S, self.commands,
            self.poses, self.floor, self.lateral, self.floor_scratch, self.leader_state, normals.values,
            normals.position, self.leader_constants,
        )

    def physics(self) -> None:
        """The world's control period with the commands; the followers charged with a contact."""
        world = self.env.world
        world.set_wheel_speeds(self.commands)
        contacts = world.step()
        if contacts is world.no_contacts:
            self.collided.fill(False)
        else:
            self.collided[...] = self.env._blame(contacts)

    def after_physics(self) -> None:
        """Sensing, reward, learning and the metrics row (`_after_physics`, `_finish_step`)."""
        env, world, config, learner = self.env, self.env.world, self.agents[0].config, self.learner
        metrics = self.trainer.metrics
        buffers = metrics.record_buffers()
        record = buffers is not None
        outcome = _after_physics(
            world._state, world._robot_row_array, world._pos_col, world._angle_col, self.poses, world.walls,
            self.readings, self.estimates, self.truth, env._last_angle, self.state, self.state_index,
            self.true_index, self.prev_state, self.prev_true, self.lost, self.sensed, self.in_band, env._unseen,
            self.collided, self.declared_lost, self.episode_end, self.reward, self._sense_floats, self._sense_ints,
            self.theta, self.w, self.e, self.order, self.n_active, self.chosen, self.n_actions, learner.alpha,
            learner.eta, config.lam, config.gamma, config.epsilon, config.target_epsilon, learner.trace_threshold,
            self.ties, self.values, record, metrics.row, *(buffers if record else self._no_buffers),
        )
        if outcome or not record:
            self._finish_step(outcome, record, buffers)
        if record:
            metrics.advance()

    def _finish_step(self, outcome: int, record: bool, buffers) -> None:
        """The rare ends of a step: a NaN state, an episode end (re-placement in Python, then the
        learning and the metrics row), an action the behaviour policy could not take; the metrics
        row of the first two steps (`MetricsTracker.record` sets up the heading memory)."""
        if outcome == _NAN:
            raise ValueError("tiling input is NaN")
        if outcome == _REPLACE:
            self._replace()
            config, learner, metrics = self.agents[0].config, self.learner, self.trainer.metrics
            outcome = _learn_and_record(
                self.theta, self.w, self.e, self.order, self.n_active, self.prev_state, self.chosen, self.reward,
                self.state_index, self.episode_end, self.n_actions, learner.alpha, learner.eta, config.lam,
                config.gamma, config.epsilon, config.target_epsilon, learner.trace_threshold, self.ties, self.values,
                record, metrics.row, self.prev_true, self.in_band, self.truth, self.declared_lost, self.collided,
                self.poses, *(buffers if record else self._no_buffers),
            )
        if outcome <= _FAILED:
            failed = _FAILED - outcome
            raise ValueError(f"action {self.chosen[failed]} has behaviour probability 0 in state {self.prev_state[failed]}")
        if not record:
            truth = np.abs(self.truth)
            self.trainer.metrics.record(self.prev_state, self.prev_true, self.in_band, self.reward, truth[:, 0],
                                        truth[:, 1], self.declared_lost, self.collided, self.poses[:, 2])

    def _replace(self) -> None:
        """`FormationEnv._replace`: its re-placement (Python), then the sensing again (`_resense`)."""
        env, world = self.env, self.env.world
        env._place_behind(np.flatnonzero(self.episode_end))
        if not _resense(world._state, world._robot_row_array, world._pos_col, world._angle_col, self.poses,
                        world.walls, self.readings, self.estimates, self.truth, env._last_angle, self.state,
                        self.state_index, self.true_index, self.lost, self.sensed, self.in_band,
                        self._sense_floats, self._sense_ints):
            raise ValueError("tiling input is NaN")

    def sync(self) -> None:
        """Bring everything outside the kernels up to date: the trainer's generator, the env's and
        the trainer's state index lists, the leader's memory."""
        self.uniforms.sync()
        self.normals.sync()
        env, trainer = self.env, self.trainer
        env.state_index = self.state_index.tolist()
        env.true_index = self.true_index.tolist()
        trainer.state_index, trainer.true_index = env.state_index, env.true_index
        env.leader.speed_m_s, env.leader._last_side = float(self.leader_state[0]), float(self.leader_state[1])


(_BODY_RADIUS, _RANGE, _COS_HALF, _SIN_HALF, _OPTIMAL_DISTANCE, _REACH, _FIELD_OF_VIEW, _BAND_LO, _BAND_HI,
 _DISTANCE_RANGE, _ANGLE_RANGE, _W_CELL, _W_DISTANCE, _W_ANGLE, _W_LOST, _W_COLLISION, _N_FLOATS) = range(17)
(_ABSOLUTE, _N1, _LOST_AFTER, _OPTIMAL, _K, _N_USE, _N_PAIRS, _N_INNER0, _N_INNER1, _N_INTS) = range(10)
"""Positions in `_pack_sensing`'s arrays (the tables follow at _N_FLOATS / _N_INTS)."""


def _pack_sensing(env) -> tuple[np.ndarray, np.ndarray]:
    """The sensing and reward constants of `env` as one float64 and one int64 array (a kernel call
    unpacks a tuple of 27 mixed values at ~4 µs, two arrays at ~0.5 µs): the scalars at the
    positions above, then cos_b, sin_b, the sensor table (k, 8) and the state grid's inner edges;
    the flags and counts, then `use` and `pairs`."""
    kernels, (inner0, inner1, n1), w = env._kernels, env._grid, env.scenario.reward
    scalars = [kernels.body_radius, kernels.range_m, kernels.cos_half, kernels.sin_half, kernels.optimal_distance,
               env._reach, env._field_of_view, env.band[0], env.band[1], env.distance_range, env.angle_range,
               w.optimal_cell, w.distance, w.angle, w.lost, w.collision]
    floats = np.concatenate([np.array(scalars, dtype=np.float64), kernels.cos_b, kernels.sin_b,
                             kernels.sensors.ravel(), inner0, inner1])
    counts = [int(env._absolute_state), n1, env.lost_after_steps, env._optimal_state, kernels.cos_b.shape[0],
              kernels.use.shape[0], kernels.pairs.shape[0], inner0.shape[0], inner1.shape[0]]
    ints = np.concatenate([np.array(counts, dtype=np.int64), kernels.use, kernels.pairs.ravel()]).astype(np.int64)
    if kernels.sensors.shape != (kernels.cos_b.shape[0], 8):
        raise ValueError(f"sensor table of shape {kernels.sensors.shape}, expected ({kernels.cos_b.shape[0]}, 8)")
    return floats, ints


@kernel
def _before_physics(theta, states, n_actions, epsilon, uniforms, position, ties, chosen, actions_norm,
                    max_wheel, commands, poses, floor, lateral, scratch, leader_state, normals, normal_position,
                    leader_constants):
    """Actions of all followers, their wheel commands (rows 1..), the leader's (row 0)."""
    act_all(theta, states, n_actions, epsilon, uniforms, position, ties, chosen)
    for i in range(chosen.shape[0]):
        for k in range(2):  # np.clip(action, -1, 1) * the wheel limit, as step_arrays
            commands[i + 1, k] = min(max(actions_norm[chosen[i], k], -1.0), 1.0) * max_wheel
    # floor_readings(track, poses[:1]) for a circle: floor = radius, centre x, y, forward, line width, spot
    points, offsets, readings = scratch[:, 0:2], scratch[:, 2], scratch[:, 3]
    _points_into(poses[:1], floor[3], lateral, points)
    circle_offsets_into(points, floor[0], floor[1], floor[2], offsets)
    _profile_into(offsets, floor[4], floor[5], readings)
    normal = normals[normal_position[0]]
    normal_position[0] += 1
    v_left, v_right, speed, side = leader_wheels(leader_state[0], leader_state[1], readings[0], readings[1],
                                                 readings[2], normal, leader_constants)
    commands[0, 0], commands[0, 1] = v_left, v_right
    leader_state[0], leader_state[1] = speed, side


_NAN, _REPLACE, _FAILED = 1, 2, -1
"""`_after_physics` / `_learn_and_record` outcomes (0 = done): a NaN grid input, an episode end
(learning and the metrics row wait for the re-placement), agent i's action had behaviour
probability 0 (returned as _FAILED - i)."""


@kernel
def _after_physics(world_state, rows, pos_col, angle_col, poses, walls, readings, estimates, truth, last_angle,
                   state, state_index, true_index, prev_state, prev_true, lost, sensed, in_band, unseen, collided,
                   declared_lost, episode_end, reward, floats, ints, theta, w, e, order, n_active, chosen, n_actions,
                   alpha, eta, lam, gamma, epsilon, target_epsilon, threshold, ties, values, record, row, state_buf,
                   true_buf, band_buf, reward_buf, distance_buf, angle_buf, losses, collisions, last_heading,
                   last_turn, heading_jerk):
    """Poses from the world's records, `_sense`, then (unless an episode ended or a grid input is
    NaN) `_learn_and_record`. Returns 0 or one of the outcomes above."""
    _poses_into(world_state, rows, pos_col, angle_col, poses)
    sensed_outcome = _sense(poses, walls, readings, estimates, truth, last_angle, state, state_index, true_index,
                            prev_state, prev_true, lost, sensed, in_band, unseen, collided, declared_lost,
                            episode_end, reward, floats, ints)
    if sensed_outcome != 0:
        return sensed_outcome
    return _learn_and_record(theta, w, e, order, n_active, prev_state, chosen, reward, state_index, episode_end,
                             n_actions, alpha, eta, lam, gamma, epsilon, target_epsilon, threshold, ties, values,
                             record, row, prev_true, in_band, truth, declared_lost, collided, poses, state_buf,
                             true_buf, band_buf, reward_buf, distance_buf, angle_buf, losses, collisions,
                             last_heading, last_turn, heading_jerk)


@kernel
def _learn_and_record(theta, w, e, order, n_active, prev_state, chosen, reward, state_index, episode_end,
                      n_actions, alpha, eta, lam, gamma, epsilon, target_epsilon, threshold, ties, values, record, row,
                      prev_true, in_band, truth, declared_lost, collided, poses, state_buf, true_buf, band_buf,
                      reward_buf, distance_buf, angle_buf, losses, collisions, last_heading, last_turn,
                      heading_jerk):
    """`learn_all` for every agent, then (with `record`) the metrics row `row` (`record_row`)."""
    failed = learn_all(theta, w, e, order, n_active, prev_state, chosen, reward, state_index, episode_end,
                       n_actions, alpha, eta, lam, gamma, epsilon, target_epsilon, threshold, ties, values)
    if failed >= 0:
        return _FAILED - failed
    if record:
        record_row(row, prev_state, prev_true, in_band, reward, truth, declared_lost, collided, poses, state_buf,
                   true_buf, band_buf, reward_buf, distance_buf, angle_buf, losses, collisions, last_heading,
                   last_turn, heading_jerk)
    return 0


@kernel
def _sense(poses, walls, readings, estimates, truth, last_angle, state, state_index, true_index, prev_state,
           prev_true, lost, sensed, in_band, unseen, collided, declared_lost, episode_end, reward, floats, ints):
    """`FormationEnv._sense` + the outcome part of `step_arrays`, in place; the previous state and
    true indices are kept in prev_*. Returns _NAN, _REPLACE (an episode ended) or 0."""
    prev_state[:] = state_index
    prev_true[:] = true_index
    if not _observe(poses, walls, readings, estimates, truth, last_angle, state, state_index, true_index, lost,
                    sensed, in_band, floats, ints):
        return _NAN
    distance_range, angle_range = floats[_DISTANCE_RANGE], floats[_ANGLE_RANGE]
    w_cell, w_distance, w_angle = floats[_W_CELL], floats[_W_DISTANCE], floats[_W_ANGLE]
    w_lost, w_collision = floats[_W_LOST], floats[_W_COLLISION]
    ended = step_outcome_into(lost, unseen, ints[_LOST_AFTER], collided, truth, true_index, ints[_OPTIMAL], w_cell,
                              w_distance, w_angle, w_lost, w_collision, distance_range, angle_range,
                              declared_lost, episode_end, reward)
    return _REPLACE if ended else 0


@kernel
def _resense(world_state, rows, pos_col, angle_col, poses, walls, readings, estimates, truth, last_angle, state,
             state_index, true_index, lost, sensed, in_band, floats, ints):
    """Poses from the world's records and `_observe` (after a re-placement). False on a NaN grid input."""
    _poses_into(world_state, rows, pos_col, angle_col, poses)
    return _observe(poses, walls, readings, estimates, truth, last_angle, state, state_index, true_index, lost,
                    sensed, in_band, floats, ints)


@kernel
def _observe(poses, walls, readings, estimates, truth, last_angle, state, state_index, true_index, lost, sensed,
             in_band, floats, ints):
    """`FormationEnv._sense` in place: IR scan, ground truth, estimator, states and their grid
    indices. False on a NaN grid input. `floats`, `ints`: `_pack_sensing`."""
    body_radius, range_m = floats[_BODY_RADIUS], floats[_RANGE]
    cos_half, sin_half = floats[_COS_HALF], floats[_SIN_HALF]
    optimal_distance, reach, field_of_view = floats[_OPTIMAL_DISTANCE], floats[_REACH], floats[_FIELD_OF_VIEW]
    band_lo, band_hi, distance_range = floats[_BAND_LO], floats[_BAND_HI], floats[_DISTANCE_RANGE]
    k, n_use, n_pairs, n_inner0, n_inner1 = ints[_K], ints[_N_USE], ints[_N_PAIRS], ints[_N_INNER0], ints[_N_INNER1]
    start = _N_FLOATS
    cos_b, sin_b = floats[start : start + k], floats[start + k : start + 2 * k]
    sensors = floats[start + 2 * k : start + 10 * k].reshape((k, 8))
    inner0 = floats[start + 10 * k : start + 10 * k + n_inner0]
    inner1 = floats[start + 10 * k + n_inner0 : start + 10 * k + n_inner0 + n_inner1]
    use = ints[_N_INTS : _N_INTS + n_use]
    pairs = ints[_N_INTS + n_use : _N_INTS + n_use + 2 * n_pairs].reshape((n_pairs, 2))
    absolute, n1 = ints[_ABSOLUTE] != 0, ints[_N1]
    scan_into(poses, walls, body_radius, cos_b, sin_b, range_m, cos_half, sin_half, readings)
    absolute_errors_into(poses, optimal_distance, truth)
    estimate_into(readings[1:], sensors, use, pairs, body_radius, cos_half, optimal_distance, estimates)
    return follower_states_into(truth, estimates, last_angle, optimal_distance, reach, field_of_view, band_lo,
                                band_hi, distance_range, absolute, inner0, inner1, n1, state, state_index,
                                true_index, lost, sensed, in_band)
