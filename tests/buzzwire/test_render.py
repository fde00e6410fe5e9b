"""numpy raster drawing: pixel mapping, exact disc stamping, camera observation and render modes."""

import math

import numpy as np
import pytest

from buzzwire import render as draw
from buzzwire.env import BuzzWireEnv


def brute_mask(view, xs, ys, radius):
    """Pixels whose centre is within radius of a point, or that contain a point (independent loops)."""
    mask = np.zeros((view.height, view.width), dtype=bool)
    for row in range(view.height):
        for col in range(view.width):
            cx = view.x_min + (col + 0.5) * view.pixel_w
            cy = view.y_max - (row + 0.5) * view.pixel_h
            mask[row, col] = np.any((xs - cx) ** 2 + (ys - cy) ** 2 <= radius * radius)
    for x, y in zip(xs, ys, strict=True):
        col = math.floor((x - view.x_min) / view.pixel_w)
        row = math.floor((view.y_max - y) / view.pixel_h)
        if 0 <= row < view.height and 0 <= col < view.width:
            mask[row, col] = True
    return mask


def test_to_pixels_puts_y_up():
    view = draw.View(x_min=0.0, y_max=10.0, pixel_w=1.0, pixel_h=2.0, height=5, width=10)
    rows, cols = draw.to_pixels(view, np.array([0.5, 9.99, 3.0]), np.array([9.5, 0.01, 5.0]))
    assert list(rows) == [0, 4, 2] and list(cols) == [0, 9, 3]


def test_stamp_equals_brute_force_with_anisotropic_pixels():
    rng = np.random.default_rng(1)
    view = draw.centred_view(0.0, 0.0, 24, 30, 0.5, 0.3)
    xs, ys = rng.uniform(-6, 6, 40), rng.uniform(-7, 7, 40)
    image = draw.blank(view)
    draw.stamp(image, view, xs, ys, 1.1, (0, 0, 0))
    assert np.array_equal(image[:, :, 0] == 0, brute_mask(view, xs, ys, 1.1))


def test_camera_observation_is_the_wire_around_the_loop():
    wire = np.column_stack((np.linspace(0, 100, 1001), np.zeros(1001)))
    env = BuzzWireEnv(observation="image", obs_ele_h=16, obs_ele_w=20, obs_pixel_size_h=0.5, obs_pixel_size_w=1.0)
    obs, _ = env.reset(options={"wire": wire, "pose": (50.0, 1.2, 0.3)})
    view = draw.centred_view(50.0, 1.2, 16, 20, 0.5, 1.0)
    expected = brute_mask(view, wire[:, 0], wire[:, 1], 1.0)
    assert expected.any()
    assert np.array_equal(np.all(obs["image"] == draw.WIRE, axis=2), expected)
    assert np.all(obs["image"][~expected] == 255)


def test_full_view_shows_wire_loop_and_feature_strip():
    env = BuzzWireEnv(render_mode="full_view")
    env.reset(seed=3)
    image = env.render()
    colours = {tuple(c) for c in image.reshape(-1, 3)}
    assert {draw.WIRE, draw.WIRE_FILL, draw.WALL, draw.LOOP, draw.ROI, draw.CROSSING} <= colours
    strip = draw.feature_strip(np.eye(1, 50, 4, dtype=np.int8)[0], (9, 9, 21, 11), 300)
    assert strip.shape == (52, 300, 3)
    # exactly one "on" cell: cell 4 of the first row, 10 x 10 pixels
    assert np.sum(np.all(strip == draw.LOOP, axis=2)) == 100


def test_rgb_array_is_the_camera_view_with_the_loop_outline():
    env = BuzzWireEnv(render_mode="rgb_array", obs_ele_h=32, obs_ele_w=64)
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (128, 256, 3)
    # the loop outline passes through the image centre region (its back and front edges cross the axis)
    assert np.any(np.all(image == draw.LOOP, axis=2))
    assert np.any(np.all(image == draw.WIRE, axis=2))


def test_wire_outline_is_offset_by_the_radius():
    wire = np.column_stack((np.linspace(0, 10, 11), np.zeros(11)))
    left, right = draw.wire_outline(wire, 1.5)
    assert left == pytest.approx(np.column_stack((wire[:, 0], np.full(11, 1.5))))
    assert right == pytest.approx(np.column_stack((wire[:, 0], np.full(11, -1.5))))
    # on a circle of radius 10 the edges are the circles of radius 11.5 and 8.5 (left = inside, CCW)
    angles = np.linspace(0, math.pi, 200)
    arc = 10 * np.column_stack((np.cos(angles), np.sin(angles)))
    left, right = draw.wire_outline(arc, 1.5)
    assert np.hypot(*left.T) == pytest.approx(np.full(200, 8.5), abs=1e-3)
    assert np.hypot(*right.T) == pytest.approx(np.full(200, 11.5), abs=1e-3)


def test_fitted_view_contains_the_points():
    points = np.array([[0.0, 0.0], [100.0, 20.0]])
    view = draw.fitted_view(points, 10.0, 512)
    assert view.width == 512 and view.height >= 40 / (120 / 512) - 1
    rows, cols = draw.to_pixels(view, points[:, 0], points[:, 1])
    assert np.all((rows >= 0) & (rows < view.height) & (cols >= 0) & (cols < view.width))
    outline = draw.loop_outline(np.array([[0, 1], [1, 1], [0, -1], [1, -1]]))
    assert outline.tolist() == [[0, 1], [1, 1], [1, -1], [0, -1], [0, 1]]
