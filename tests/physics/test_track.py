import math

import numpy as np
import pytest

from formation.physics.track import TRACKS, Circle, Ellipse, RoundedRectangle


@pytest.fixture(params=["circle", "ellipse", "rounded_rectangle"])
def track(request):
    return TRACKS[request.param]()


def test_tracks_mapping_defaults():
    assert TRACKS["circle"]().radius == 0.5
    assert isinstance(TRACKS["ellipse"](), Ellipse)


def test_lengths():
    assert Circle(radius=0.3).length == pytest.approx(2 * math.pi * 0.3)
    a, b = 0.6, 0.4
    h = ((a - b) / (a + b)) ** 2
    ramanujan = math.pi * (a + b) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h)))  # error ~ h^5, here ~1e-9
    assert Ellipse(a, b).length == pytest.approx(ramanujan, rel=1e-8)


def test_point_at_project_round_trip(track):
    s = np.random.default_rng(0).uniform(0, track.length, 500)
    s_back, lateral = track.project(track.point_at(s))
    assert np.allclose(s_back, s, atol=1e-9) and np.allclose(lateral, 0.0, atol=1e-12)
    # wrapping modulo the length
    assert np.allclose(track.point_at(s + track.length), track.point_at(s))


def test_tangent_is_direction_of_increasing_s(track):
    s = np.linspace(0, track.length, 50, endpoint=False)
    ds = 1e-6
    step = track.point_at(s + ds) - track.point_at(s - ds)
    assert np.allclose(np.arctan2(step[:, 1], step[:, 0]), track.tangent_at(s), atol=1e-6)
    # unit speed: arc length parameterisation (the ellipse interpolates t(s) linearly: ~2e-4)
    assert np.allclose(np.hypot(step[:, 0], step[:, 1]) / (2 * ds), 1.0, atol=1e-3)


def test_signed_offset_is_positive_on_the_left(track):
    s = np.linspace(0, track.length, 40, endpoint=False)
    heading = track.tangent_at(s)
    left = np.column_stack([-np.sin(heading), np.cos(heading)])
    for offset in (0.01, -0.02):
        s_back, lateral = track.project(track.point_at(s) + offset * left)
        assert np.allclose(lateral, offset, atol=1e-9)
        gap = (s_back - s + track.length / 2) % track.length - track.length / 2  # s = 0 may come back as length
        assert np.allclose(gap, 0.0, atol=1e-9)


def test_circle_travels_ccw_and_offset_sign_by_hand():
    circle = Circle(radius=0.5, centre=(1.0, 2.0))
    assert np.allclose(circle.point_at(0.0), [1.5, 2.0])
    assert circle.tangent_at(0.0) == pytest.approx(math.pi / 2)
    s, lateral = circle.project(np.array([[1.2, 2.0], [1.0, 2.7]]))  # inside (left of CCW), outside
    assert np.allclose(lateral, [0.3, -0.2]) and np.allclose(s, [0.0, 0.5 * math.pi / 2])


def test_ellipse_project_matches_brute_force_nearest_point():
    ellipse = Ellipse(0.6, 0.4, centre=(0.1, -0.1))
    rng = np.random.default_rng(3)
    points = rng.uniform(-0.9, 0.9, (300, 2))
    t = np.linspace(0, 2 * np.pi, 20_001)
    dense = np.column_stack([0.1 + 0.6 * np.cos(t), -0.1 + 0.4 * np.sin(t)])
    nearest = np.sqrt(((points[:, None, :] - dense[None, :, :]) ** 2).sum(-1)).min(axis=1)
    s, lateral = ellipse.project(points)
    # never farther than the best dense sample, and within the dense sampling's error of it
    assert np.all(np.abs(lateral) <= nearest + 1e-12)
    assert np.allclose(np.abs(lateral), nearest, atol=1e-6)
    # the reported s is the nearest point: its distance equals |lateral|
    assert np.allclose(np.hypot(*(points - ellipse.point_at(s)).T), np.abs(lateral), atol=1e-9)
    # sign: + inside (left of CCW travel)
    inside = ((points[:, 0] - 0.1) / 0.6) ** 2 + ((points[:, 1] + 0.1) / 0.4) ** 2 < 1
    assert np.all((lateral > 0) == inside)


def test_polyline_is_evenly_spaced(track):
    points = track.polyline(200)
    closed = np.vstack([points, points[:1]])
    gaps = np.hypot(*np.diff(closed, axis=0).T)
    assert points.shape == (200, 2)
    assert np.allclose(gaps, track.length / 200, rtol=1e-3)


def test_invalid_sizes_are_rejected():
    with pytest.raises(ValueError):
        Circle(radius=0.0)
    with pytest.raises(ValueError):
        Ellipse(semi_x=-1.0)


def test_arc_delta_takes_the_short_way_round():
    circle = Circle(radius=1.0)  # length 2 pi
    assert circle.arc_delta(0.1, 0.3) == pytest.approx(0.2)
    assert circle.arc_delta(6.2, 0.1) == pytest.approx(0.1 + 2 * math.pi - 6.2)  # across s = 0
    assert circle.arc_delta(0.1, 6.2) == pytest.approx(-(0.1 + 2 * math.pi - 6.2))
    assert np.allclose(circle.arc_delta(np.array([0.0, 1.0]), np.array([1.0, 0.0])), [1.0, -1.0])


def test_rounded_rectangle_against_a_hand_built_dense_outline():
    track = RoundedRectangle(half_x=0.6, half_y=0.4, corner_radius=0.15, centre=(0.05, -0.02))
    a, b, r = 0.45, 0.25, 0.15
    assert track.length == pytest.approx(4 * (a + b) + 2 * math.pi * r)
    # reference outline: 4 sides and 4 quarter arcs, sampled every ~0.2 mm
    u = np.linspace(0.0, 1.0, 5001)
    phi = u * math.pi / 2
    parts = [
        np.column_stack([np.full_like(u, a + r), -b + 2 * b * u]),
        np.column_stack([a - 2 * a * u, np.full_like(u, b + r)]),
        np.column_stack([np.full_like(u, -a - r), b - 2 * b * u]),
        np.column_stack([-a + 2 * a * u, np.full_like(u, -b - r)]),
    ]
    for cx, cy, start in ((a, b, 0.0), (-a, b, math.pi / 2), (-a, -b, math.pi), (a, -b, 1.5 * math.pi)):
        parts.append(np.column_stack([cx + r * np.cos(start + phi), cy + r * np.sin(start + phi)]))
    dense = np.vstack(parts) + [0.05, -0.02]
    points = np.random.default_rng(4).uniform(-0.8, 0.8, (300, 2))
    nearest = np.sqrt(((points[:, None, :] - dense[None, :, :]) ** 2).sum(-1)).min(axis=1)
    s, lateral = track.project(points)
    assert np.all(np.abs(lateral) <= nearest + 1e-12)
    assert np.allclose(np.abs(lateral), nearest, atol=2e-5)  # sampling error of the reference
    assert np.allclose(np.hypot(*(points - track.point_at(s)).T), np.abs(lateral), atol=1e-9)
    # + inside (left of CCW travel): inside the outline <=> within r of the inner rectangle or inside it
    q = np.clip(points - [0.05, -0.02], [-a, -b], [a, b])
    inside = np.hypot(*(points - [0.05, -0.02] - q).T) < r
    assert np.all((lateral > 0) == inside)
    # s = 0 at the middle of the right side, heading +y
    assert np.allclose(track.point_at(0.0), [0.05 + a + r, -0.02]) and track.tangent_at(0.0) == pytest.approx(math.pi / 2)
