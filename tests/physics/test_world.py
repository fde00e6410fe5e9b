import math

import numpy as np
import pytest

from formation.physics.epuck import AXLE_M, BODY_RADIUS_M, MAX_WHEEL_SPEED_M_S
from formation.physics.kinematics import unicycle_step
from formation.physics.track import Circle, Ellipse
from formation.physics.world import World, WorldConfig, line_up


def drive(world, speeds, steps):
    """Hold the same wheel speeds for `steps` periods; return the list of Contacts."""
    contacts = []
    for _ in range(steps):
        world.set_wheel_speeds(np.asarray(speeds, dtype=float))
        contacts.append(world.step())
    return contacts


def test_straight_drive_covers_v_t():
    world = World(1, poses=np.array([[-0.5, 0.0, 0.0]]))
    drive(world, [[0.1, 0.1]], 100)  # 5 s at 0.1 m/s
    x, y, heading = world.poses()[0]
    assert world.time_s == pytest.approx(5.0)
    assert x + 0.5 == pytest.approx(0.5, rel=0.01) and abs(y) < 1e-9 and abs(heading) < 1e-9


def test_spin_in_place_gives_omega():
    world = World(1, poses=np.array([[0.0, 0.0, 0.0]]))
    v_left, v_right = -0.04, 0.04
    headings = []
    for _ in range(20):  # 1 s; unwrap the heading every period
        drive(world, [[v_left, v_right]], 1)
        headings.append(world.poses()[0, 2])
    turned = np.unwrap([0.0, *headings])[-1]
    assert turned == pytest.approx((v_right - v_left) / AXLE_M * 1.0, rel=0.01)
    assert np.allclose(world.poses()[0, :2], 0.0, atol=1e-9)


def test_speeds_are_clipped():
    world = World(2, poses=np.array([[-0.5, 0.3, 0.0], [-0.5, -0.3, 0.0]]))
    world.set_wheel_speeds(np.array([[1.0, 5.0], [-0.05, 0.05]]))
    assert np.allclose(world.wheel_speeds, [[MAX_WHEEL_SPEED_M_S, MAX_WHEEL_SPEED_M_S], [-0.05, 0.05]])
    drive(world, [[1.0, 5.0], [0.0, 0.0]], 20)
    assert world.poses()[0, 0] + 0.5 == pytest.approx(MAX_WHEEL_SPEED_M_S * 1.0, rel=1e-6)


def test_free_robots_land_exactly_on_the_unicycle_arc():
    rng = np.random.default_rng(5)
    world = World(3)
    poses = world.poses()
    for _ in range(30):
        wheels = rng.uniform(-0.15, 0.15, (3, 2))
        world.set_wheel_speeds(wheels)
        contacts = world.step()
        assert not contacts.any
        clipped = np.clip(wheels, -MAX_WHEEL_SPEED_M_S, MAX_WHEEL_SPEED_M_S)
        v = clipped.mean(axis=1)
        omega = (clipped[:, 1] - clipped[:, 0]) / AXLE_M
        poses = unicycle_step(poses, v, omega, 0.05)
        assert np.allclose(world.poses(), poses, atol=1e-9)


def test_head_on_robots_report_a_contact_and_stop_at_touching_distance():
    world = World(2, poses=np.array([[-0.1, 0.0, 0.0], [0.1, 0.0, math.pi]]))
    contacts = drive(world, [[0.1, 0.1], [0.1, 0.1]], 40)
    assert contacts[0].pairs == () and not contacts[0].any
    touching = [c for c in contacts if c.pairs]
    assert touching and all(c.pairs == ((0, 1),) for c in touching)
    assert touching[-1].robot.tolist() == [True, True] and not touching[-1].wall.any()
    gap = np.hypot(*(world.poses()[0, :2] - world.poses()[1, :2]))
    assert gap == pytest.approx(2 * BODY_RADIUS_M, abs=1e-3)  # no interpenetration beyond ~1 mm
    assert contacts[-1].pairs == ((0, 1),)  # still pushing: reported every period, not only at begin
    # backing off ends the contact
    after = drive(world, [[-0.1, -0.1], [-0.1, -0.1]], 5)
    assert after[-1].pairs == ()


def test_robot_driven_into_a_wall_is_flagged_and_stopped():
    world = World(2, poses=np.array([[0.6, 0.0, 0.0], [-0.6, 0.0, 0.0]]))
    contacts = drive(world, [[0.12, 0.12], [0.0, 0.0]], 60)  # 3 s: more than the 0.163 m to the wall
    assert contacts[-1].wall.tolist() == [True, False] and contacts[-1].pairs == ()
    face = world.walls[:, 0].max()
    assert face == pytest.approx(0.8)
    assert world.poses()[0, 0] == pytest.approx(face - BODY_RADIUS_M, abs=1e-3)


def test_pushing_is_limited_by_traction():
    """By hand: the free pusher (0.1 m/s) hits a resting robot of equal mass inelastically, so both move at
    0.05 m/s; afterwards both tractions saturate (equal and opposite), the net force is zero and the pair
    keeps 0.05 m/s instead of reaching the commanded 0.1 m/s (unbounded traction would reach it)."""
    for traction in (1.47, 0.3):
        world = World(
            2,
            WorldConfig(traction_force_n=traction),
            poses=np.array([[-0.1, 0.0, 0.0], [-0.1 + 2 * BODY_RADIUS_M + 0.002, 0.0, 0.0]]),
        )
        contacts = drive(world, [[0.1, 0.1], [0.0, 0.0]], 40)
        assert all(c.pairs == ((0, 1),) for c in contacts)
        assert np.allclose(world.velocities()[:, 0], 0.05, atol=1e-3)
        assert np.allclose(world.velocities()[:, 1:], 0.0, atol=1e-6)


def test_walls_property_is_the_square_of_inner_faces():
    world = World(1, WorldConfig(arena_side_m=2.0))
    walls = world.walls
    assert walls.shape == (4, 4) and not walls.flags.writeable
    assert np.allclose(np.abs(walls), 1.0)
    # consecutive segments are joined, closing the square
    assert np.allclose(walls[:, 2:], np.roll(walls[:, :2], -1, axis=0))


def test_same_commands_give_identical_poses_and_reset_reproduces():
    rng = np.random.default_rng(11)
    commands = rng.uniform(-0.13, 0.13, (1000, 4, 2))
    start = line_up(Circle(), 4, spacing=0.09)

    def rollout(world):
        world.reset(start)
        trace = []
        for wheels in commands:
            world.set_wheel_speeds(wheels)
            world.step()
            trace.append(world.poses())
        return np.array(trace)

    world = World(4, poses=start)
    first = rollout(world)
    assert first.shape == (1000, 4, 3)
    again = rollout(world)  # reset rebuilt the space: identical
    fresh = rollout(World(4, poses=start))
    assert np.array_equal(first, again) and np.array_equal(first, fresh)
    assert world.time_s == pytest.approx(50.0)


def test_reset_rebuilds_the_space_and_zeroes_state():
    world = World(2, poses=np.array([[-0.1, 0.0, 0.0], [0.1, 0.0, math.pi]]))
    drive(world, [[0.1, 0.1], [0.1, 0.1]], 30)
    old_space = world.space
    world.reset(np.array([[0.0, 0.3, 0.0], [0.0, -0.3, 0.0]]))
    assert world.space is not old_space and world.time_s == 0.0
    assert np.allclose(world.wheel_speeds, 0.0) and np.allclose(world.velocities(), 0.0)
    assert np.allclose(world.poses(), [[0.0, 0.3, 0.0], [0.0, -0.3, 0.0]])
    assert not world.step().any  # the old contact is forgotten
    world.reset(np.zeros((3, 3)) + [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.4, 0.0, 0.0]])
    assert world.n_robots == 3


def test_place_teleports_at_rest():
    world = World(2)
    drive(world, [[0.1, 0.05], [0.1, 0.1]], 5)
    world.place(1, np.array([0.2, -0.3, 4.0]))
    assert np.allclose(world.poses()[1], [0.2, -0.3, 4.0 - 2 * math.pi])
    assert np.allclose(world.velocities()[1], 0.0)
    world.set_wheel_speeds(np.array([[0.0, 0.0], [0.1, 0.1]]))
    world.step()
    assert np.allclose(world.poses()[1], unicycle_step(np.array([0.2, -0.3, 4.0]), 0.1, 0.0, 0.05))


def test_pymunk_queries_see_robots_with_own_group_filter():
    import pymunk

    world = World(2, poses=np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]]))
    hit = world.space.segment_query_first((0.0, 0.0), (0.5, 0.0), 0.0, pymunk.ShapeFilter(group=1))
    assert hit is not None and hit.point.x == pytest.approx(0.2 - BODY_RADIUS_M)


@pytest.mark.parametrize("track", [Circle(), Ellipse()])
def test_line_up_spacing_along_the_track(track):
    poses = line_up(track, 5, spacing=0.15, s0=0.4)
    s, lateral = track.project(poses[:, :2])
    gaps = (s[:-1] - s[1:]) % track.length
    assert np.allclose(gaps, 0.15) and np.allclose(lateral, 0.0, atol=1e-9)
    assert np.allclose(poses[:, 2], track.tangent_at(s))


def test_world_rejects_bad_shapes():
    with pytest.raises(ValueError):
        World(3, poses=np.zeros((2, 3)))
    with pytest.raises(ValueError):
        World(0, poses=np.zeros((0, 3)))
    with pytest.raises(ValueError):
        WorldConfig(substeps=0)


def _numpy_velocities(speeds, headings, velocities, touching, limit, period, axle):
    """The command maths in numpy (the world's path above 12 robots until 2026-12-16): rows of
    (vx, vy, omega) for the control bodies and for the robots."""
    wheels = np.clip(speeds, -limit, limit)
    v = 0.5 * wheels.sum(axis=1)
    half_turn = (wheels[:, 1] - wheels[:, 0]) * period / (2.0 * axle)
    safe = np.where(half_turn == 0.0, 1.0, half_turn)
    chord = v * np.where(half_turn == 0.0, 1.0, np.sin(safe) / safe)
    mid = headings + half_turn
    target = np.column_stack([chord * np.cos(mid), chord * np.sin(mid), half_turn * 2.0 / period])
    return target, np.where(touching[:, None], velocities, target)


@pytest.mark.parametrize("crowded", [False, True])
@pytest.mark.parametrize("n", [3, 20])
def test_command_velocities_equal_the_numpy_formulas(crowded, n):
    rng = np.random.default_rng(13)
    if crowded:  # robots in a row 8 cm apart, centre to centre: many contacts
        start = np.column_stack([np.arange(n) * 0.08 - 0.7, rng.uniform(-0.02, 0.02, n), rng.uniform(-3, 3, n)])
    else:
        start = line_up(Circle(radius=0.6), n, spacing=0.12)
    world = World(n, poses=start)
    cfg = world.config
    touched = 0
    for wheels in rng.uniform(-0.16, 0.16, (150, n, 2)):
        wheels[0] = (0.05, 0.05)  # straight: the chord speed is v
        headings, velocities = world.poses()[:, 2], world.velocities()
        touching = world._recorder.touch_count > 0
        world.set_wheel_speeds(wheels)
        contacts = world.step()
        touched += contacts.any
        control, robot = _numpy_velocities(wheels, headings, velocities, touching, cfg.max_wheel_speed_m_s,
                                           cfg.control_period_s, cfg.axle_m)
        assert np.allclose(world._write[world._control_row_array], control, rtol=0, atol=1e-15)
        assert np.allclose(world._write[world._robot_row_array], robot, rtol=0, atol=1e-15)
        assert np.array_equal(world.wheel_speeds, np.clip(wheels, -cfg.max_wheel_speed_m_s, cfg.max_wheel_speed_m_s))
    if crowded:
        assert touched > 10  # the robots in contact kept their velocities
