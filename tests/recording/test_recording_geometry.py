"""Pure helpers of formation.recording: geometry, trail ring buffer, log colour scale."""

import math

import matplotlib
import numpy as np
import pytest

from formation.recording import (
    RecordSchedule,
    TrailBuffer,
    closed_loop,
    cone_outlines,
    heading_ticks,
    heatmap_image,
    log_share_position,
    turbo_rgb,
)

BEARINGS = np.radians([-17, -49, -90, -153, 153, 90, 49, 17])


def test_heading_ticks_hand_computed():
    poses = np.array([[1.0, 2.0, 0.0], [0.0, 0.0, math.pi / 2], [-1.0, 0.5, math.pi]])
    ticks = heading_ticks(poses, 0.1)
    expected_tips = [[1.1, 2.0], [0.0, 0.1], [-1.1, 0.5]]
    np.testing.assert_allclose(ticks[:, 0], poses[:, :2])
    np.testing.assert_allclose(ticks[:, 1], expected_tips, atol=1e-12)


def test_cone_outline_of_one_forward_sensor_hand_computed():
    # robot at (1, 2) facing +y; only a sensor at bearing 0 sees something
    poses = np.array([[1.0, 2.0, math.pi / 2]])
    distances = np.array([[np.inf, 0.05]])
    half = math.radians(20)
    outlines = cone_outlines(poses, distances, np.array([1.0, 0.0]), aperture_rad=2 * half, range_m=0.15, body_radius=0.037, n_arc=5)
    assert outlines.shape == (1, 7, 2)
    apex = np.array([1.0, 2.037])
    np.testing.assert_allclose(outlines[0, 0], apex, atol=1e-12)
    np.testing.assert_allclose(outlines[0, -1], apex, atol=1e-12)
    # arc from heading - half (right) to heading + half (left), each 0.15 from the apex
    right = apex + 0.15 * np.array([math.cos(math.pi / 2 - half), math.sin(math.pi / 2 - half)])
    left = apex + 0.15 * np.array([math.cos(math.pi / 2 + half), math.sin(math.pi / 2 + half)])
    np.testing.assert_allclose(outlines[0, 1], right, atol=1e-12)
    np.testing.assert_allclose(outlines[0, 5], left, atol=1e-12)
    np.testing.assert_allclose(outlines[0, 3], apex + [0.0, 0.15], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(outlines[0, 1:-1] - apex, axis=1), 0.15)


def test_cones_only_for_finite_readings_in_robot_sensor_order():
    rng = np.random.default_rng(3)
    poses = np.c_[rng.uniform(-1, 1, (4, 2)), rng.uniform(-math.pi, math.pi, 4)]
    distances = np.where(rng.random((4, 8)) < 0.3, rng.uniform(0, 0.15, (4, 8)), np.inf)
    distances[0, 0] = np.nan  # a NaN reading counts as inactive too
    outlines = cone_outlines(poses, distances, BEARINGS, aperture_rad=0.7, range_m=0.15, body_radius=0.037)
    active = [(r, s) for r in range(4) for s in range(8) if np.isfinite(distances[r, s])]
    assert len(outlines) == len(active)
    for outline, (r, s) in zip(outlines, active):
        direction = poses[r, 2] + BEARINGS[s]
        np.testing.assert_allclose(outline[0], poses[r, :2] + 0.037 * np.array([math.cos(direction), math.sin(direction)]))
        mid = outline[1 + outline.shape[0] // 2 - 1]  # middle arc point (n_arc odd)
        np.testing.assert_allclose(mid - outline[0], 0.15 * np.array([math.cos(direction), math.sin(direction)]), atol=1e-12)


def test_no_active_cone_gives_empty_array():
    outlines = cone_outlines(np.zeros((2, 3)), np.full((2, 8), np.inf), BEARINGS, aperture_rad=0.7, range_m=0.15)
    assert outlines.shape == (0, 11, 2)


def test_closed_loop_repeats_first_point_once():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    closed = closed_loop(square)
    assert closed.shape == (4, 2) and np.array_equal(closed[-1], square[0])
    assert np.array_equal(closed_loop(closed), closed)


def test_trail_buffer_keeps_last_k_oldest_first():
    trail = TrailBuffer(n_robots=2, length=3)
    history = []
    for k in range(7):
        row = np.array([[k, 10 * k], [-k, 0.5 * k]], dtype=float)
        history.append(row)
        trail.push(row)
        expected = np.stack(history[-3:], axis=1)  # (2, <=3, 2), oldest first
        np.testing.assert_array_equal(trail.ordered(), expected)


def test_trail_buffer_rejects_empty_length():
    with pytest.raises(ValueError):
        TrailBuffer(2, 0)


def test_turbo_polynomial_matches_matplotlib_turbo():
    t = np.linspace(0, 1, 257)
    reference = np.round(matplotlib.colormaps["turbo"](t)[:, :3] * 255)
    ours = turbo_rgb(t).astype(float)
    assert np.max(np.abs(ours - reference)) <= 0.04 * 255
    assert np.mean(np.abs(ours - reference)) <= 0.01 * 255


def test_log_share_position_hand_computed():
    visits = np.array([[0, 1], [999, 0]])  # shares 0, 1e-3, 0.999, 0
    position = log_share_position(visits, floor=1e-4)
    assert np.isnan(position[0, 0]) and np.isnan(position[1, 1])
    assert position[0, 1] == pytest.approx(0.25)  # log10(1e-3) = -3 of -4
    assert position[1, 0] == pytest.approx(1 - math.log10(1 / 0.999) / 4)
    tiny = log_share_position(np.array([[1, 10**6]]), floor=1e-4)
    assert tiny[0, 0] == 0.0  # below the floor: clamped to the bottom colour, still coloured


def test_heatmap_image_orientation_and_white_unvisited():
    visits = np.zeros((9, 9), dtype=np.int64)
    visits[5, 8] = 900  # distance tile 5, most positive angle tile
    visits[0, 0] = 100  # most negative distance and angle
    image = heatmap_image(visits, floor=1e-4)
    assert image.shape == (9, 9, 3) and image.dtype == np.uint8
    white = np.all(image == 255, axis=-1)
    assert white.sum() == 81 - 2
    # rows = angle, most positive at the top; columns = distance
    # 256-level look-up: within 3 of the exact colour per channel
    np.testing.assert_allclose(image[0, 5], turbo_rgb(1 + math.log10(0.9) / 4), atol=3)
    np.testing.assert_allclose(image[8, 0], turbo_rgb(1 + math.log10(0.1) / 4), atol=3)
    assert not np.array_equal(image[0, 5], image[8, 0])


def test_trail_restart_drops_one_robots_history_only():
    trail = TrailBuffer(n_robots=2, length=4)
    for k in range(3):
        trail.push(np.array([[k, 0.0], [k, 1.0]]))
    trail.restart(1)
    trail.push(np.array([[3.0, 0.0], [9.0, 9.0]]))  # robot 1 re-placed far away
    ordered = trail.ordered()
    np.testing.assert_array_equal(ordered[0], [[0, 0], [1, 0], [2, 0], [3, 0]])
    np.testing.assert_array_equal(ordered[1], np.full((4, 2), 9.0))  # no segment back to the old place
    trail.clear()
    assert trail.ordered().shape == (2, 0, 2)
    trail.push(np.array([[5.0, 5.0], [6.0, 6.0]]))
    np.testing.assert_array_equal(trail.ordered(), [[[5, 5]], [[6, 6]]])


def test_record_schedule_bursts_and_interval():
    schedule = RecordSchedule(metrics_every=100, world_every=1000, world_burst=3)
    steps = range(0, 2500)
    assert [s for s in steps if schedule.world_due(s)] == [0, 1, 2, 1000, 1001, 1002, 2000, 2001, 2002]
    assert [s for s in steps if schedule.burst_starts(s)] == [0, 1000, 2000]
    assert sum(schedule.metrics_due(s) for s in steps) == 25
    off = RecordSchedule(metrics_every=0, world_every=0)
    assert not any(off.world_due(s) or off.metrics_due(s) or off.burst_starts(s) for s in steps)
    with pytest.raises(AttributeError):
        schedule.world_burst = 5  # frozen
