"""The compiled sensing kernels against their references: numpy `scan`, a brute-force cone,
`embedded.estimator.Estimator`, `absolute_errors`, the numpy floor-sensor model; and the compiled
form of each kernel against its interpreted (plain Python) form."""

import math

import numpy as np
import pytest

from embedded.estimator import Estimator
from formation import jit
from formation.physics import epuck
from formation.physics.track import TRACKS
from formation.physics.world import World
from formation.sensors import kernels
from formation.sensors.estimator import FRONT_SENSORS, absolute_errors
from formation.sensors.floor import floor_readings, floor_sensor_points, line_profile
from formation.sensors.noise import NoiseConfig, apply_noise
from formation.sensors.proximity import scan

APERTURE = math.radians(70.0)
WALLS = World(1).walls


def _sensing(aperture=APERTURE, optimal=0.13):
    return kernels.SensingKernels(
        body_radius=epuck.BODY_RADIUS_M, bearings=epuck.IR_BEARINGS_RAD, range_m=0.15,
        aperture_rad=aperture, optimal_distance=optimal, use=FRONT_SENSORS,
    )


def _layouts(rng, count, n=5):
    """Chains like the formation (followers behind the one in front), some hugging walls or
    overlapping, and scattered robots."""
    for trial in range(count):
        if trial % 2:
            poses = np.column_stack([rng.uniform(-0.76, 0.76, n), rng.uniform(-0.76, 0.76, n), rng.uniform(-math.pi, math.pi, n)])
        else:
            poses = np.empty((n, 3))
            poses[0] = rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7), rng.uniform(-math.pi, math.pi)
            for i in range(1, n):
                gap, turn = rng.uniform(0.06, 0.25), rng.uniform(-1.2, 1.2)
                back = poses[i - 1, 2] + math.pi + turn
                poses[i, :2] = poses[i - 1, :2] + gap * np.array([math.cos(back), math.sin(back)])
                poses[i, 2] = poses[i - 1, 2] + rng.uniform(-0.8, 0.8)
            poses[:, :2] = np.clip(poses[:, :2], -0.79, 0.79) + rng.uniform(-1e-3, 1e-3, (n, 2))
            # (the jitter keeps robots clipped into a corner from coinciding exactly: there a disc's
            # boundary passes through the apex and the last bit decides whether it is seen)
        yield poses


@pytest.mark.parametrize("aperture", [APERTURE, math.radians(40.0), math.radians(120.0)])
def test_scan_kernel_equals_the_numpy_scan(aperture):
    sensing = _sensing(aperture=aperture)
    rng = np.random.default_rng(11)
    finite = 0
    for poses in _layouts(rng, 400):
        got, want = sensing.scan(poses, WALLS), scan(poses, WALLS, aperture_rad=aperture)
        assert np.array_equal(np.isinf(got), np.isinf(want))
        seen = np.isfinite(want)
        np.testing.assert_allclose(got[seen], want[seen], rtol=0.0, atol=1e-12)
        finite += int(seen.sum())
    assert finite > 1000


def test_scan_kernel_apex_inside_another_robot_reads_zero():
    poses = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])  # ps0/ps7 apexes inside the robot ahead
    got = _sensing().scan(poses, np.zeros((0, 4)))
    assert got[0, 0] == 0.0 and got[0, 7] == 0.0
    assert np.array_equal(np.isinf(got), np.isinf(scan(poses, np.zeros((0, 4)))))


def _brute_force_segment(apex, axis_angle, half, range_m, segment, n=200_001):
    """Nearest point of a segment inside a circular sector, by dense sampling of the segment."""
    t = np.linspace(0.0, 1.0, n)
    points = segment[:2] + t[:, None] * (segment[2:] - segment[:2])
    rel = points - apex
    dist = np.hypot(rel[:, 0], rel[:, 1])
    angle = np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - axis_angle)))
    inside = (np.abs(angle) <= half) & (dist <= range_m)
    return dist[inside].min() if inside.any() else math.inf


def test_scan_kernel_cone_edge_exactly_parallel_to_a_wall():
    # cos/sin of the half angle 0.6/0.8 (exact in binary up to rounding of both) and a wall
    # along the edge line's direction: the edge's half-plane test sees slope == 0 exactly
    cos_half, sin_half = 0.6, 0.8
    half = math.atan2(sin_half, cos_half)
    poses = np.array([[0.0, 0.0, 0.0]])
    out = np.empty((1, 1))
    for wall in (np.array([0.05, -0.02, 0.05 + 0.06, -0.02 + 0.08]), np.array([0.08, 0.0, 0.08 + 0.03, 0.04])):
        kernels.scan_into(poses, wall[None, :], 0.0, np.array([1.0]), np.array([0.0]), 0.15, cos_half, sin_half, out)
        want = _brute_force_segment(np.zeros(2), 0.0, half, 0.15, wall)
        assert out[0, 0] == pytest.approx(want, abs=1e-5)
        assert math.isfinite(out[0, 0])


def test_scan_kernel_walls_against_brute_force():
    rng = np.random.default_rng(5)
    half = APERTURE / 2
    sensing = _sensing()
    checked = 0
    for _ in range(60):
        pose = np.array([[rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi)]])
        wall = rng.uniform(-0.4, 0.4, 4)
        got = sensing.scan(pose, wall[None, :])[0]
        for k, bearing in enumerate(epuck.IR_BEARINGS_RAD):
            axis = pose[0, 2] + bearing
            apex = pose[0, :2] + epuck.BODY_RADIUS_M * np.array([math.cos(axis), math.sin(axis)])
            want = _brute_force_segment(apex, axis, half, 0.15, wall, n=20_001)
            if math.isinf(want):
                assert math.isinf(got[k]) or got[k] > 0.15 - 1e-4
            else:
                assert got[k] == pytest.approx(want, abs=2e-5)
                checked += 1
    assert checked > 20


def test_estimate_kernel_equals_the_embedded_estimator():
    sensing = _sensing()
    reference = Estimator(body_radius=epuck.BODY_RADIUS_M, bearings=epuck.IR_BEARINGS_RAD, range_m=0.15,
                          optimal_distance=0.13, use=FRONT_SENSORS, aperture_rad=APERTURE)
    rng = np.random.default_rng(2)
    noise = NoiseConfig(distance_sigma_m=0.004)
    rows = 0
    for poses in _layouts(rng, 400):
        readings = scan(poses, WALLS)
        for distances in (readings, apply_noise(readings, noise, rng, range_m=0.15)):  # noise: inconsistent pairs
            got = sensing.estimate(distances[1:])
            want = np.array([reference(row) for row in distances[1:].tolist()], dtype=float)
            np.testing.assert_array_equal(got[:, 2], want[:, 2])
            np.testing.assert_allclose(got[:, :2], want[:, :2], rtol=0.0, atol=1e-12)
            rows += len(want)
    assert rows > 3000


def test_absolute_errors_kernel_equals_absolute_errors():
    sensing = _sensing()
    rng = np.random.default_rng(4)
    for poses in _layouts(rng, 200):
        poses[:, 2] += rng.integers(-3, 4, len(poses)) * 2 * math.pi  # unwrapped headings too
        got = sensing.absolute_errors(poses)
        distance, bearing = absolute_errors(poses, 0.13)
        np.testing.assert_allclose(got[:, 0], distance, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(got[:, 1], bearing, rtol=0.0, atol=1e-12)


def test_sensing_kernels_reject_a_bad_aperture():
    with pytest.raises(ValueError, match="aperture"):
        _sensing(aperture=math.pi)


@pytest.mark.skipif(not jit.ENABLED, reason="numba not installed: the kernels are the interpreted ones")
def test_compiled_sensing_kernels_equal_their_interpreted_form():
    sensing = _sensing()
    rng = np.random.default_rng(8)
    for poses in _layouts(rng, 30):
        args = (poses, WALLS, sensing.body_radius, sensing.cos_b, sensing.sin_b, 0.15, sensing.cos_half, sensing.sin_half)
        compiled, interpreted = np.empty((5, 8)), np.empty((5, 8))
        kernels.scan_into(*args, compiled)
        jit.interpreted(kernels.scan_into)(*args, interpreted)
        assert np.array_equal(compiled, interpreted)
        est = (compiled[1:], sensing.sensors, sensing.use, sensing.pairs, sensing.body_radius, sensing.cos_half, 0.13)
        got, want = np.empty((4, 3)), np.empty((4, 3))
        kernels.estimate_into(*est, got)
        jit.interpreted(kernels.estimate_into)(*est, want)
        assert np.array_equal(got, want)


@pytest.mark.parametrize("name", sorted(TRACKS))
def test_floor_readings_equal_the_numpy_model(name):
    track = TRACKS[name]()
    rng = np.random.default_rng(6)
    poses = np.column_stack([rng.uniform(-0.7, 0.7, 300), rng.uniform(-0.7, 0.7, 300), rng.uniform(-4, 4, 300)])
    points = floor_sensor_points(poses).reshape(-1, 2)
    np.testing.assert_allclose(track.lateral_offset(points), track.project(points)[1], rtol=0.0, atol=1e-15)
    want = line_profile(track.project(points)[1]).reshape(-1, 3)
    np.testing.assert_allclose(floor_readings(track, poses), want, rtol=0.0, atol=1e-12)
    assert floor_readings(track, poses).shape == (300, 3)
