import math

import numpy as np
import pytest

from formation.physics.track import TRACKS, Circle, Ellipse


@pytest.fixture(params=["circle", "ellipse"])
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
