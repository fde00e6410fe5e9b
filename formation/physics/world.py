"""The Pymunk world: a square arena and N e-pucks driven by (left, right) wheel speeds.

Model (docs/physics.md has the details and the measured numbers):

* SI units, Pymunk 7 space without gravity (top view), ``collision_slop`` 1e-4 m.
* Arena: 4 static segments whose inner faces form a square of side ``arena_side_m`` centred on the
  origin; `World.walls` gives these faces as a (4, 4) array x0, y0, x1, y1 for the IR scanner.
* e-puck: a dynamic disc (SPEC §2 radius and mass) tied to a kinematic control body by a PivotJoint and
  a GearJoint with ``max_bias = 0`` (pure velocity constraints) whose ``max_force`` is the tyre
  traction (pymunk's ``examples/tank.py`` pattern, also ARGoS' Chipmunk e-puck).
* Drive: once per control period the clipped wheel speeds give (v, omega); the control body moves at
  the exact chord speed v * sinc(omega T / 2) along the mid-period heading with angular velocity omega,
  so a free robot lands exactly on the unicycle arc after T. Chipmunk integrates positions *before* it
  solves constraints, so through the joints alone a new command would only act from the second
  substep; a robot that touches nothing therefore also gets the command velocity directly (its
  traction reaches full speed within 13 ms anyway). A robot in contact keeps its velocity and is driven
  by the traction-limited joints only, so pushes are bounded by the traction force.
* Velocities of all bodies are written with one batched set per period and poses read with one
  batched get (setting attributes from Python costs more than the physics), made on pymunk's cffi
  handles while pymunk has no deferred work queued (`_DirectChipmunk`: its Python wrappers cost more
  than the physics of a few bodies), else through ``pymunk.batch`` and ``Space.step``. The command
  maths (clip, v, omega, chord speed, mid-period heading) is one compiled loop (`_velocities_into`).
* Contacts: ``space.on_collision`` begin/separate callbacks keep the set of touching pairs; `step`
  reports every robot-robot pair and robot-wall contact that existed at any time during the period.
* `reset` rebuilds the Space from scratch, so a run depends only on the poses and the commands.
  Shapes of robot i use ``ShapeFilter(group=i + 1)`` so Pymunk queries can skip the robot's own body.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pymunk
import pymunk.batch as batch

from formation.physics import epuck
from formation.physics.contacts import Contacts, ContactRecorder
from formation.jit import kernel
from formation.physics.track import Circle, Track

ROBOT_COLLISION_TYPE = 1
"""Pymunk collision_type of the e-puck shapes."""
WALL_COLLISION_TYPE = 2
"""Pymunk collision_type of the arena walls."""
ROBOT_CATEGORY = 0b01
"""ShapeFilter category bit of the e-puck shapes."""
WALL_CATEGORY = 0b10
"""ShapeFilter category bit of the arena walls."""

_READ_FIELDS = (
    batch.BodyFields.ANGLE | batch.BodyFields.POSITION | batch.BodyFields.VELOCITY | batch.BodyFields.ANGULAR_VELOCITY
)
_WRITE_FIELDS = batch.BodyFields.VELOCITY | batch.BodyFields.ANGULAR_VELOCITY

@dataclass(frozen=True)
class WorldConfig:
    """Physical and numerical parameters of the world (SI units)."""

    control_period_s: float = 0.05
    """Control period T: wheel speeds are held constant for this long (V-REP's default 50 ms)."""
    substeps: int = 4
    """Physics substeps per control period (12.5 ms each by default)."""
    solver_iterations: int = 5
    """Pymunk solver iterations per substep."""
    arena_side_m: float = 1.6
    """Inner side of the square arena, centred on the origin."""
    wall_thickness_m: float = 0.02
    """Thickness of the wall segments (outside the inner faces)."""
    collision_slop_m: float = 1e-4
    """Allowed overlap of shapes; Pymunk's default 0.1 would be 3 robot radii."""
    body_radius_m: float = epuck.BODY_RADIUS_M
    """Radius of the e-puck disc."""
    mass_kg: float = epuck.MASS_KG
    """Mass of an e-puck."""
    axle_m: float = epuck.AXLE_M
    """Distance between the wheels."""
    max_wheel_speed_m_s: float = epuck.MAX_WHEEL_SPEED_M_S
    """Wheel speed commands are clipped to +- this."""
    traction_force_n: float = epuck.TRACTION_FORCE_N
    """max_force of the PivotJoint: the largest force the floor exerts on a robot."""
    traction_torque_n_m: float = epuck.TRACTION_TORQUE_N_M
    """max_force of the GearJoint: the largest torque the floor exerts on a robot."""
    shell_friction: float = epuck.SHELL_FRICTION
    """Friction coefficient of shells and walls."""
    shell_elasticity: float = epuck.SHELL_ELASTICITY
    """Elasticity of shells and walls."""

    def __post_init__(self) -> None:
        if not (self.control_period_s > 0 and self.substeps >= 1 and self.solver_iterations >= 1):
            raise ValueError("control_period_s must be > 0, substeps and solver_iterations >= 1")
        if not (self.arena_side_m > 2 * self.body_radius_m and self.collision_slop_m >= 0):
            raise ValueError("arena must be wider than a robot and collision_slop_m >= 0")

    @property
    def substep_s(self) -> float:
        """Length of one physics substep."""
        return self.control_period_s / self.substeps


def line_up(track: Track, n: int, spacing: float, s0: float = 0.0) -> np.ndarray:
    """Poses (n, 3) on the track: robot 0 (the leader) at arc length s0, robot i at s0 - i * spacing.

    Headings are the track's direction of travel; spacing is measured along the track (m).
    """
    s = s0 - spacing * np.arange(n)
    points = track.point_at(s)
    return np.column_stack([points, np.atleast_1d(track.tangent_at(s))])


class World:
    """Square arena with N e-pucks; robot 0 is the leader, robot i >= 1 is follower_i.

    `set_wheel_speeds` stores clipped commands, `step` advances one control period and returns the
    period's `Contacts`, `poses` reads (N, 3) poses. `reset` rebuilds the Space from scratch.
    """

    def __init__(self, n_robots: int, config: WorldConfig | None = None, poses: np.ndarray | None = None) -> None:
        self.config = config if config is not None else WorldConfig()
        if poses is None:  # on the default circle, 4 body radii apart (closer if they would not fit)
            circle = Circle()
            poses = line_up(circle, n_robots, spacing=min(4.0 * self.config.body_radius_m, circle.length / n_robots))
        self.reset(poses)
        if self.n_robots != n_robots:
            raise ValueError(f"poses has {self.n_robots} rows, expected n_robots = {n_robots}")

    # ------------------------------------------------------------------ build
    def reset(self, poses: np.ndarray) -> None:
        """Rebuild the Space from scratch with robots at poses (N, 3), at rest, wheel speeds zero."""
        poses = np.asarray(poses, dtype=np.float64)
        if poses.ndim != 2 or poses.shape[1] != 3 or poses.shape[0] < 1:
            raise ValueError(f"poses must have shape (N, 3) with N >= 1, got {poses.shape}")
        cfg = self.config
        n = poses.shape[0]
        space = pymunk.Space()
        space.iterations = cfg.solver_iterations
        space.collision_slop = cfg.collision_slop_m
        self._add_walls(space)
        self._bodies: list[pymunk.Body] = []
        self._controls: list[pymunk.Body] = []
        shape_index: dict[pymunk.Shape, int] = {}
        moment = pymunk.moment_for_circle(cfg.mass_kg, 0.0, cfg.body_radius_m)
        for i, (x, y, heading) in enumerate(poses):
            body = pymunk.Body(cfg.mass_kg, moment)
            body.position = (float(x), float(y))
            body.angle = float(heading)
            shape = pymunk.Circle(body, cfg.body_radius_m)
            shape.friction = cfg.shell_friction
            shape.elasticity = cfg.shell_elasticity
            shape.collision_type = ROBOT_COLLISION_TYPE
            shape.filter = pymunk.ShapeFilter(group=i + 1, categories=ROBOT_CATEGORY)
            control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            control.position = body.position
            control.angle = body.angle
            pivot = pymunk.PivotJoint(control, body, (0.0, 0.0), (0.0, 0.0))
            pivot.max_bias = 0.0
            pivot.max_force = cfg.traction_force_n
            gear = pymunk.GearJoint(control, body, 0.0, 1.0)
            gear.max_bias = 0.0
            gear.max_force = cfg.traction_torque_n_m
            space.add(body, shape, control, pivot, gear)
            self._bodies.append(body)
            self._controls.append(control)
            shape_index[shape] = i
        recorder = ContactRecorder(shape_index, n)
        space.on_collision(
            ROBOT_COLLISION_TYPE, ROBOT_COLLISION_TYPE, begin=recorder.begin_robot, separate=recorder.separate_robot
        )
        space.on_collision(
            ROBOT_COLLISION_TYPE, WALL_COLLISION_TYPE, begin=recorder.begin_wall, separate=recorder.separate_wall
        )
        self._space = space
        self._recorder = recorder
        self._n = n
        self._steps = 0
        self._map_rows()
        self._substep_s = cfg.substep_s
        self._substeps = cfg.substeps
        self._half_turn_per_m_s = cfg.control_period_s / (2.0 * cfg.axle_m)
        self._speeds = np.zeros((n, 2))  # the last commanded wheel speeds, unclipped
        self._commands = np.zeros((n, 5))  # left, right, half turn, chord speed, omega (`_commands_into`)
        self._to_omega = 2.0 / cfg.control_period_s
        self._no_wall = np.zeros(n, dtype=bool)
        self._no_wall.flags.writeable = False
        self._no_contacts = Contacts(pairs=(), wall=self._no_wall)
        self._read()
        self._check_layout()

    def _check_layout(self) -> None:
        """The batch records must agree with Pymunk's attributes (guards against a layout change)."""
        rows = self._state[self._robot_rows]
        expected = [(body.angle, body.position.x, body.position.y) for body in self._bodies]
        found = [(row[self._angle_col], row[self._pos_col], row[self._pos_col + 1]) for row in rows.tolist()]
        if expected != found:
            raise RuntimeError(f"pymunk.batch record layout changed: expected {expected}, read {found}")

    def _add_walls(self, space: pymunk.Space) -> None:
        cfg = self.config
        half = cfg.arena_side_m / 2.0
        t = cfg.wall_thickness_m
        c = half + t / 2.0  # segment centre line, so the inner face is at +-half
        e = half + t  # extend past the corners
        faces = [((-half, -half), (half, -half)), ((half, -half), (half, half)),
                 ((half, half), (-half, half)), ((-half, half), (-half, -half))]  # fmt: skip
        centres = [((-e, -c), (e, -c)), ((c, -e), (c, e)), ((e, c), (-e, c)), ((-c, e), (-c, -e))]
        for a, b in centres:
            wall = pymunk.Segment(space.static_body, a, b, t / 2.0)
            wall.friction = cfg.shell_friction
            wall.elasticity = cfg.shell_elasticity
            wall.collision_type = WALL_COLLISION_TYPE
            wall.filter = pymunk.ShapeFilter(categories=WALL_CATEGORY)
            space.add(wall)
        self._walls = np.array([[*a, *b] for a, b in faces], dtype=np.float64)
        self._walls.flags.writeable = False

    def _map_rows(self) -> None:
        """Find the rows of robot and control bodies in Pymunk's batch iteration order."""
        ids = batch.Buffer()
        batch.get_space_bodies(self._space, batch.BodyFields.BODY_ID, ids)
        order = {body_id: row for row, body_id in enumerate(memoryview(ids.int_buf()).cast("P"))}
        self._n_rows = len(order)
        robot_rows = [order[b.id] for b in self._bodies]
        control_rows = [order[c.id] for c in self._controls]
        self._robot_rows = _as_index(robot_rows)
        self._robot_row_array = np.asarray(robot_rows, dtype=np.int64)
        self._control_row_array = np.asarray(control_rows, dtype=np.int64)
        self._read_stride, self._angle_col, self._pos_col, self._vel_col = _read_layout()
        self._write = np.zeros((self._n_rows, 3))
        self._write_buffer = batch.Buffer()
        self._write_buffer.set_float_buf(self._write.reshape(-1))
        self._read_buffer = batch.Buffer()
        self._chipmunk = _DirectChipmunk.bind(self._space, self._write_buffer, self._read_buffer)

    def _read(self) -> None:
        self._read_buffer.clear()
        batch.get_space_bodies(self._space, _READ_FIELDS, self._read_buffer)
        self._flat_state = np.frombuffer(self._read_buffer.float_buf(), dtype=np.float64)

    @property
    def _state(self) -> np.ndarray:
        """Last read body records as (rows, stride): angle, x, y, vx, vy, omega in layout order."""
        return self._flat_state.reshape(self._n_rows, self._read_stride)

    # ------------------------------------------------------------------ control
    def set_wheel_speeds(self, speeds: np.ndarray) -> None:
        """Command (N, 2) wheel speeds (left, right) in m/s, clipped to +- max; held from the next step on."""
        self._speeds[...] = speeds  # `step` clips them and computes the velocities in one compiled loop

    def step(self) -> Contacts:
        """Advance one control period with the commanded wheel speeds; return its contacts."""
        recorder = self._recorder
        _velocities_into(self._speeds, self.config.max_wheel_speed_m_s, self._half_turn_per_m_s, self._to_omega,
                         self._commands, self._flat_state, self._robot_row_array, self._control_row_array,
                         self._read_stride, self._angle_col, self._vel_col, recorder.touch_count,
                         recorder.n_touching == 0, self._write)
        direct = self._chipmunk
        space = self._space
        if direct is not None and not (space._bodies_to_check or space._add_later or space._remove_later
                                       or space._post_step_callbacks or space._removed_shapes):
            direct.step(space, recorder, self._substep_s, self._substeps)
            self._flat_state = direct.state()
        else:  # pymunk's public calls (the same Chipmunk calls, plus pymunk's bookkeeping)
            batch.set_space_bodies(space, _WRITE_FIELDS, self._write_buffer)
            recorder.start_period()
            dt = self._substep_s
            for _ in range(self._substeps):
                space.step(dt)
            self._read()
        self._steps += 1
        if not recorder.period_pairs and not recorder.period_walls:
            return self._no_contacts
        wall = np.zeros(self._n, dtype=bool)
        wall[list(recorder.period_walls)] = True
        wall.flags.writeable = False
        return Contacts(pairs=tuple(sorted(recorder.period_pairs)), wall=wall)

    def place(self, i: int, pose: np.ndarray) -> None:
        """Teleport robot i to pose (x, y, heading) at rest (its wheel command is kept)."""
        x, y, heading = (float(value) for value in pose)
        for body in (self._bodies[i], self._controls[i]):
            body.position = (x, y)
            body.angle = heading
            body.velocity = (0.0, 0.0)
            body.angular_velocity = 0.0
        self._space.reindex_shapes_for_body(self._bodies[i])
        self._read()

    # ------------------------------------------------------------------ state
    def poses(self) -> np.ndarray:
        """New (N, 3) array of poses (x, y, heading), headings wrapped to (-pi, pi]."""
        out = np.empty((self._n, 3))
        _poses_into(self._state, self._robot_row_array, self._pos_col, self._angle_col, out)
        return out

    def poses_into(self, out: np.ndarray) -> None:
        """`poses` into an existing (N, 3) float64 array (no allocation)."""
        _poses_into(self._state, self._robot_row_array, self._pos_col, self._angle_col, out)

    def velocities(self) -> np.ndarray:
        """New (N, 3) array of body velocities (vx, vy, omega) in the world frame."""
        return self._state[self._robot_rows, self._vel_col : self._vel_col + 3].copy()

    @property
    def no_contacts(self) -> Contacts:
        """The `Contacts` object `step` returns whenever nothing touched (test it with `is`)."""
        return self._no_contacts

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return self._n

    @property
    def wheel_speeds(self) -> np.ndarray:
        """Copy of the clipped (N, 2) wheel speed command."""
        limit = self.config.max_wheel_speed_m_s
        return np.clip(self._speeds, -limit, limit)

    @property
    def time_s(self) -> float:
        """Simulated time since the last reset."""
        return self._steps * self.config.control_period_s

    @property
    def walls(self) -> np.ndarray:
        """Inner faces of the arena walls, (4, 4) read-only array of x0, y0, x1, y1."""
        return self._walls

    @property
    def space(self) -> pymunk.Space:
        """The Pymunk space, for queries (e.g. sensor equivalence tests); do not add or remove bodies."""
        return self._space


class _DirectChipmunk:
    """`World.step`'s per-period calls made on pymunk's cffi handles directly.

    For a few bodies pymunk's Python wrappers cost more than the physics (`Space.step` runs its
    add/remove bookkeeping four times a period, `batch.set/get_space_bodies` build their C
    structs per call). These are the same Chipmunk calls in the same order —
    `cpSpaceEachBody(set)`, `cpSpaceStep` per substep with the space locked, `cpSpaceEachBody(get)` —
    made only while pymunk has no deferred work queued (`World.step` checks each period and
    otherwise uses the public calls). tests/physics checks both give the same world bit for bit.
    `bind` returns None when this pymunk version lacks the handles.
    """

    def __init__(self, lib, ffi, space: pymunk.Space, write: batch.Buffer, read: batch.Buffer) -> None:
        self._ffi = ffi
        self._cp_step, self._each_body, self._cp_space = lib.cpSpaceStep, lib.cpSpaceEachBody, space._space
        self._set_fn = ffi.addressof(lib, "pmSpaceBodySetIteratorFuncBatched")
        self._get_fn = ffi.addressof(lib, "pmSpaceBodyGetIteratorFuncBatched")
        self._set_data, self._get_data = ffi.new("pmBatchedData *"), ffi.new("pmBatchedData *")
        for data, fields, buffer in ((self._set_data, _WRITE_FIELDS, write), (self._get_data, _READ_FIELDS, read)):
            data.fields = fields.value
            data.floatArray = buffer._float_arr
            data.intArray = buffer._int_arr
        self._write_floats, self._read_floats, self._read_ints = write._float_arr, read._float_arr, read._int_arr
        self._float_size = ffi.sizeof("cpFloat")
        self._view, self._view_pointer, self._view_count = None, None, -1

    @classmethod
    def bind(cls, space: pymunk.Space, write: batch.Buffer, read: batch.Buffer) -> _DirectChipmunk | None:
        try:
            from pymunk._chipmunk import ffi, lib

            for name in ("_bodies_to_check", "_add_later", "_remove_later", "_post_step_callbacks",
                         "_removed_shapes", "_locked", "threaded"):
                getattr(space, name)
            if space.threaded:
                return None
            return cls(lib, ffi, space, write, read)
        except (ImportError, AttributeError):
            return None

    def step(self, space: pymunk.Space, recorder: ContactRecorder, dt: float, substeps: int) -> None:
        """Write the velocity records, step `substeps` times, read the body records."""
        floats = self._write_floats
        count, floats.num = floats.num, 0
        self._each_body(self._cp_space, self._set_fn, self._set_data)
        floats.num = count
        recorder.start_period()
        space._locked = True
        try:
            for _ in range(substeps):
                self._cp_step(self._cp_space, dt)
        finally:
            space._locked = False
        self._read_floats.num = 0
        self._read_ints.num = 0
        self._each_body(self._cp_space, self._get_fn, self._get_data)

    def state(self) -> np.ndarray:
        """The body records just read, as a flat float64 array: a view of pymunk's buffer, made
        again only when pymunk has moved or resized it."""
        floats = self._read_floats
        pointer, count = floats.arr, floats.num
        if pointer != self._view_pointer or count != self._view_count:
            self._view = np.frombuffer(self._ffi.buffer(pointer, self._float_size * count), dtype=np.float64)
            self._view_pointer, self._view_count = pointer, count
        return self._view


def _read_layout() -> tuple[int, int, int, int]:
    """(stride, angle column, position column, velocity column) of the `_READ_FIELDS` batch records.

    Pymunk >= 7.4 reports the layout. Pymunk 7.3 has no layout query and packs fields by flag value
    (position, angle, velocity, angular velocity). `World._check_layout` verifies the result on every
    build. In both versions the write records (velocity, angular velocity) are (vx, vy, omega).
    """
    get_layout = getattr(batch, "get_body_layout", None)
    if get_layout is None:  # pymunk 7.3
        return 6, 2, 0, 3
    layout = get_layout(_READ_FIELDS)
    write = get_layout(_WRITE_FIELDS)
    if write.float_stride != 3 or write[batch.BodyFields.VELOCITY][0] != 0:
        raise RuntimeError("unexpected pymunk.batch write layout")
    fields = batch.BodyFields
    return layout.float_stride, layout[fields.ANGLE][0], layout[fields.POSITION][0], layout[fields.VELOCITY][0]


@kernel
def _poses_into(state, rows, pos_col, angle_col, out):
    """Poses of the body records `state[rows]` into `out` (N, 3), headings wrapped to (-pi, pi]
    by `kinematics.wrap_angle`'s formula."""
    two_pi = 2.0 * math.pi
    for i in range(rows.shape[0]):
        r = rows[i]
        out[i, 0] = state[r, pos_col]
        out[i, 1] = state[r, pos_col + 1]
        out[i, 2] = math.pi - (math.pi - state[r, angle_col]) % two_pi


@kernel
def _commands_into(speeds, limit, to_half_turn, to_omega, commands):
    """Per robot, from (left, right) wheel speeds: clipped left, right, half the period's turn
    omega T / 2, the chord speed v sin(omega T / 2) / (omega T / 2) (v when straight), omega."""
    for i in range(speeds.shape[0]):
        left, right = speeds[i, 0], speeds[i, 1]
        left = -limit if left < -limit else (limit if left > limit else left)
        right = -limit if right < -limit else (limit if right > limit else right)
        half_turn = (right - left) * to_half_turn
        v = 0.5 * (left + right)
        chord = v * math.sin(half_turn) / half_turn if half_turn != 0.0 else v
        commands[i, 0], commands[i, 1], commands[i, 2] = left, right, half_turn
        commands[i, 3], commands[i, 4] = chord, half_turn * to_omega


@kernel
def _targets_into(commands, flat_state, robot_rows, control_rows, stride, angle_col, vel_col, touch_count,
                         free, write):
    """Command velocities (vx, vy, omega) along the mid-period heading into the write records of
    each robot's control body, and of the robot itself unless it touches something (then it keeps
    the velocity last read)."""
    for i in range(commands.shape[0]):
        robot = robot_rows[i]
        mid = flat_state[robot * stride + angle_col] + commands[i, 2]
        vx = commands[i, 3] * math.cos(mid)
        vy = commands[i, 3] * math.sin(mid)
        control = control_rows[i]
        write[control, 0], write[control, 1], write[control, 2] = vx, vy, commands[i, 4]
        if free or touch_count[i] == 0:
            write[robot, 0], write[robot, 1], write[robot, 2] = vx, vy, commands[i, 4]
        else:
            for k in range(3):
                write[robot, k] = flat_state[robot * stride + vel_col + k]


@kernel
def _velocities_into(speeds, limit, to_half_turn, to_omega, commands, flat_state, robot_rows, control_rows,
                     stride, angle_col, vel_col, touch_count, free, write):
    """`World.step`'s velocity records: `_commands_into`, then `_targets_into`, in one call."""
    _commands_into(speeds, limit, to_half_turn, to_omega, commands)
    _targets_into(commands, flat_state, robot_rows, control_rows, stride, angle_col, vel_col, touch_count, free,
                  write)


def _as_index(rows: list[int]) -> slice | np.ndarray:
    """Rows as a slice when they are evenly spaced (numpy views, no copies), else an index array."""
    if len(rows) >= 2:
        stride = rows[1] - rows[0]
        if stride > 0 and rows == list(range(rows[0], rows[0] + stride * len(rows), stride)):
            return slice(rows[0], rows[-1] + 1, stride)
    elif len(rows) == 1:
        return slice(rows[0], rows[0] + 1)
    return np.asarray(rows, dtype=np.intp)
