"""`World.step` drives Chipmunk through pymunk's cffi handles (`_DirectChipmunk`): the same
world as pymunk's public calls, bit for bit, with contacts, teleports and queued pymunk work."""

import numpy as np

from formation.physics.world import World, line_up
from formation.physics.track import Circle


def _worlds(n):
    poses = line_up(Circle(radius=0.3), n, spacing=0.075)  # tight: robots and walls get touched
    direct, public = World(n, poses=poses), World(n, poses=poses)
    public._chipmunk = None
    assert direct._chipmunk is not None
    return direct, public


def test_direct_and_public_stepping_give_the_same_world():
    direct, public = _worlds(5)
    rng = np.random.default_rng(3)
    touched = 0
    for step in range(1500):
        speeds = rng.uniform(-0.15, 0.15, (5, 2))
        for world in (direct, public):
            world.set_wheel_speeds(speeds)
        a, b = direct.step(), public.step()
        assert a.pairs == b.pairs and np.array_equal(a.wall, b.wall)
        touched += a.any
        if step % 200 == 7:
            pose = np.array([0.5, -0.5, 1.0])
            direct.place(2, pose)
            public.place(2, pose)
        assert np.array_equal(direct.poses(), public.poses())
        assert np.array_equal(direct.velocities(), public.velocities())
    assert touched > 100  # contacts (the traction-limited path) were exercised


def test_queued_pymunk_work_sends_a_step_through_pymunk():
    direct, public = _worlds(3)
    calls = []
    direct.space.add_post_step_callback(lambda space, key: calls.append(key), "probe")
    public.space.add_post_step_callback(lambda space, key: calls.append(key), "probe")
    for world in (direct, public):
        world.set_wheel_speeds(np.full((3, 2), 0.05))
        world.step()
    assert calls == ["probe", "probe"]  # the direct path stood aside while the callback was queued
    for _ in range(50):
        direct.step(), public.step()
    assert np.array_equal(direct.poses(), public.poses())
