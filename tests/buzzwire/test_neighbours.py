"""The env's grid-restricted hit test, progress index and features equal the whole-wire brute force."""

import math

import numpy as np
import pytest

from buzzwire.actions import action_table, transition, wrap_angle
from buzzwire.env import BuzzWireEnv
from buzzwire.features import loop_features
from buzzwire.geometry import hits, progress_index, to_loop_frame
from buzzwire.neighbours import NeighbourGrid
from buzzwire.wires import four_left_corners, sample_wire


def brute(cfg, wire, walls, pose):
    """Reference values on every wire and wall point, written without the grid."""
    pose = (pose[0], pose[1], wrap_angle(pose[2]))
    obstacles = np.concatenate((wire, walls))
    hit = hits(pose, obstacles, diameter=cfg.diameter, length=cfg.length, thickness=cfg.thickness)
    progress = progress_index(pose[:2], wire)
    u, w = to_loop_frame(wire[:, 0], wire[:, 1], pose)
    features = loop_features(
        u, w, np.arange(len(wire)), theta=pose[2], progress=progress,
        diameter=cfg.diameter, length=cfg.length, distance_roi=cfg.distance_roi,
    )
    return hit, progress, features


def assert_same_features(fast, reference):
    """Equal up to float rounding (numpy may round a subset and the whole array differently)."""
    for name in ("d_bd", "d_ac"):
        assert (getattr(fast, name) is None) == (getattr(reference, name) is None), name
        if getattr(reference, name) is not None:
            assert getattr(fast, name) == pytest.approx(getattr(reference, name), abs=1e-9), name
    assert fast.theta == reference.theta
    assert fast.phi == pytest.approx(reference.phi, abs=1e-9)
    assert fast.roi_point == pytest.approx(reference.roi_point, abs=1e-9)


def wires():
    rng = np.random.default_rng(42)
    return [
        sample_wire(rng, "sine", amp_max=20.0),
        sample_wire(rng, "corner"),
        sample_wire(rng, "switched", n_points=300),  # coarse: 0.33 between points
        four_left_corners(),
    ]


@pytest.mark.parametrize("wire_number", range(4))
def test_reset_at_random_poses_matches_brute_force(wire_number):
    wire = wires()[wire_number]
    env = BuzzWireEnv()
    env.reset(options={"wire": wire})
    walls = env.walls.copy()
    rng = np.random.default_rng(wire_number)
    counts = {"hit": 0, "free": 0}
    for _ in range(150):
        k = int(rng.integers(len(wire)))
        heading = math.atan2(*(wire[min(k + 1, len(wire) - 1)] - wire[max(k - 1, 0)])[::-1])
        pose = (wire[k, 0] + rng.uniform(-7, 7), wire[k, 1] + rng.uniform(-7, 7), heading + rng.uniform(-1.6, 1.6))
        hit, progress, features = brute(env.config, wire, walls, pose)
        if hit:
            counts["hit"] += 1
            with pytest.raises(ValueError, match="hits"):
                env.reset(options={"wire": wire, "pose": pose})
            continue
        counts["free"] += 1
        _, info = env.reset(options={"wire": wire, "pose": pose})
        assert info["progress_index"] == progress
        assert_same_features(env.features, features)
    assert counts["hit"] > 20 and counts["free"] > 20


def test_every_action_from_valid_poses_matches_brute_force():
    wire = wires()[1]
    env = BuzzWireEnv(theta_step=0.4, x_step=2.0, y_step=2.0)
    env.reset(options={"wire": wire})
    walls = env.walls.copy()
    moves = action_table(2.0, 2.0, 0.4)
    rng = np.random.default_rng(7)
    tried = 0
    for _ in range(40):
        k = int(rng.integers(len(wire)))
        pose = (wire[k, 0] + rng.uniform(-3, 3), wire[k, 1] + rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi))
        if brute(env.config, wire, walls, pose)[0]:
            continue
        for action in range(27):
            env.reset(options={"wire": wire, "pose": pose})
            _, _, _, _, info = env.step(action)
            attempted = transition(pose, tuple(moves[action]), "local")
            hit, progress, features = brute(env.config, wire, walls, attempted)
            assert info["hit"] == hit
            if not hit:
                assert info["progress_index"] == progress
                assert_same_features(env.features, features)
            tried += 1
    assert tried >= 27 * 10


def test_far_from_the_wire_falls_back_to_the_whole_wire():
    # a loop placed 30 from a short wire: no point in its 3 x 3 cells, the answer must still be exact
    wire = np.column_stack((np.linspace(0, 10, 101), np.zeros(101)))
    env = BuzzWireEnv(goal=10.0)
    _, info = env.reset(options={"wire": wire, "pose": (5.0, 30.0, 0.0)})
    assert info["progress_index"] == progress_index((5.0, 30.0), wire)


def test_grid_block_contains_every_point_within_the_radius():
    rng = np.random.default_rng(0)
    points = rng.uniform(-50, 50, (3000, 2))
    grid = NeighbourGrid(points[:2000], points[2000:], radius=6.5)
    for q in rng.uniform(-50, 50, (200, 2)):
        near = grid.around(*q)
        close = np.flatnonzero(np.linalg.norm(points[:2000] - q, axis=1) <= 6.5)
        assert set(close) <= set(near.wire_index)
        walls_close = points[2000:][np.linalg.norm(points[2000:] - q, axis=1) <= 6.5]
        assert np.array_equal(near.x[: near.n_wire], points[near.wire_index, 0])
        near_walls = {tuple(p) for p in np.column_stack((near.x[near.n_wire :], near.y[near.n_wire :]))}
        assert {tuple(p) for p in walls_close} <= near_walls
        assert np.array_equal(near.linked, np.diff(near.wire_index) == 1)
    with pytest.raises(ValueError):
        NeighbourGrid(points, points, radius=0.0)
