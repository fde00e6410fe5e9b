"""Equivalence of the analytic cone scan with Pymunk ray fans on 1000 random layouts.

Reference: for every sensor, Pymunk ``segment_query_first`` rays of length ``range_m`` from the
sensor, spread uniformly across the cone *including both edge rays* (spacing <= 1 deg), plus one
ray aimed at every wall end point inside the cone (nudged 1e-7 m into the wall). Each ray's hit
is a point of some shape inside the sector, so the exact answer can never exceed the fan minimum:
``analytic <= fan + 1e-9``.

Upper tolerance (derived): the nearest point x* (distance d) lies either on an edge ray (sampled
exactly) or strictly inside the cone where the shape's boundary is perpendicular to the line of
sight and contains a disc of radius kappa tangent at x* (kappa = body radius for robots, the wall
radius for capsules, infinite for thin walls). The fan ray nearest in angle is off by
delta <= spacing / 2 and hits that tangent disc at most at
``(d + kappa) cos(delta) - sqrt(kappa^2 - (d + kappa)^2 sin(delta)^2)``, which grows with d; for a
thin segment whose end lies between x* and that ray the aimed end point ray is even closer. So
``fan - analytic <= tol = bound(d = range_m, kappa_min, delta) + 1e-7``. A fan can miss a shape
whose nearest point is within tol of the range (the near ray's hit lies just past it); that is the
only allowed detected/not-detected disagreement.

Pymunk caveat: a ray query against a fat ``Segment`` (radius > 0) ignores the round end caps when
the ray's line crosses the offset side (Chipmunk ``cpSegmentShapeSegmentQuery`` tests the caps only
in its ``else`` branch), so it can report the side farther away than a cap hit (seen here: 0.097 m
instead of 0.030 m; ``test_pymunk_fat_segment_query_skips_caps``). The reference therefore adds the
two end-cap circles explicitly; a capsule is exactly that union.
"""

import math

import numpy as np
import pymunk
import pytest

from formation.sensors.proximity import APERTURE_RAD, BODY_RADIUS_M, IR_BEARINGS_RAD, RANGE_M, scan

N_LAYOUTS = 1000
MAX_SPACING = math.radians(1.0)
MARGIN = 5e-4  # minimum clearance between bodies, m
NUDGE = 1e-7


def tangent_disc_excess(d: float, kappa: float, delta: float) -> float:
    """Extra distance along a ray off by delta, to a disc of radius kappa whose nearest point is
    at distance d."""
    if math.isinf(kappa):
        return d / math.cos(delta) - d
    big = d + kappa
    return big * math.cos(delta) - math.sqrt(kappa * kappa - (big * math.sin(delta)) ** 2) - d


def seg_point_distance(p, w):
    a, b = np.asarray(w[:2]), np.asarray(w[2:])
    e = b - a
    t = np.clip(np.dot(p - a, e) / np.dot(e, e), 0.0, 1.0)
    return float(np.linalg.norm(a + t * e - p))


def random_layout(rng):
    """Robots inside a thin-or-capsule box arena, plus a few free walls; nothing overlaps."""
    side = rng.uniform(0.25, 0.5)
    wall_radius = 0.0 if rng.random() < 0.5 else rng.uniform(0.005, 0.02)
    aperture = APERTURE_RAD
    if rng.random() >= 0.5:
        aperture = rng.uniform(math.radians(10), math.radians(120))
    corners = [(0, 0), (side, 0), (side, side), (0, side)]
    box = np.array([[*corners[i], *corners[(i + 1) % 4]] for i in range(4)], dtype=np.float64)
    clear = BODY_RADIUS_M + wall_radius + MARGIN
    centres: list[np.ndarray] = []
    for _ in range(rng.integers(1, 7)):
        for _attempt in range(50):
            c = rng.uniform(clear, side - clear, 2)
            if all(np.linalg.norm(c - o) >= 2 * BODY_RADIUS_M + MARGIN for o in centres):
                centres.append(c)
                break
    free = []
    for _ in range(rng.integers(0, 4)):
        for _attempt in range(50):
            w = rng.uniform(0.0, side, 4)
            if np.hypot(w[2] - w[0], w[3] - w[1]) > 0.01 and all(
                seg_point_distance(c, w) >= clear for c in centres
            ):
                free.append(w)
                break
    walls = np.vstack([box, *free]) if free else box
    poses = np.column_stack([np.array(centres), rng.uniform(-np.pi, np.pi, len(centres))])
    return poses, walls, wall_radius, aperture


def pymunk_fan(poses, walls, wall_radius, aperture):
    """Fan minimum (R, 8) from Pymunk ray queries, and the fan's angular spacing."""
    space = pymunk.Space()
    for i, (x, y, _) in enumerate(poses):
        body = pymunk.Body(body_type=pymunk.Body.STATIC)
        body.position = (x, y)
        circle = pymunk.Circle(body, BODY_RADIUS_M)
        circle.filter = pymunk.ShapeFilter(group=i + 1)
        space.add(body, circle)
    for w in walls:
        space.add(pymunk.Segment(space.static_body, (w[0], w[1]), (w[2], w[3]), wall_radius))
        if wall_radius > 0:  # explicit end caps: see the module docstring
            for end in ((w[0], w[1]), (w[2], w[3])):
                space.add(pymunk.Circle(space.static_body, wall_radius, end))
    n_rays = math.ceil(aperture / MAX_SPACING) + 1
    offsets = np.linspace(-aperture / 2, aperture / 2, n_rays)
    ends = []  # wall end points nudged into their wall
    for w in walls:
        a, b = w[:2], w[2:]
        u = (b - a) / np.linalg.norm(b - a)
        ends += [a + NUDGE * u, b - NUDGE * u]
    out = np.full((len(poses), len(IR_BEARINGS_RAD)), np.inf)
    for i, (x, y, heading) in enumerate(poses):
        own = pymunk.ShapeFilter(group=i + 1)
        for k, bearing in enumerate(IR_BEARINGS_RAD):
            axis = heading + bearing
            ox, oy = x + BODY_RADIUS_M * math.cos(axis), y + BODY_RADIUS_M * math.sin(axis)
            angles = list(axis + offsets)
            for p in ends:
                rel = math.atan2(p[1] - oy, p[0] - ox) - axis
                rel = (rel + math.pi) % (2 * math.pi) - math.pi
                if abs(rel) <= aperture / 2 - 1e-6:
                    angles.append(axis + rel)
            best = math.inf
            for ang in angles:
                end = (ox + RANGE_M * math.cos(ang), oy + RANGE_M * math.sin(ang))
                hit = space.segment_query_first((ox, oy), end, 0.0, own)
                if hit is not None:
                    best = min(best, hit.alpha * RANGE_M)
            out[i, k] = best
    return out, aperture / (n_rays - 1)


@pytest.fixture(scope="module")
def comparisons():
    rng = np.random.default_rng(20261212)
    rows = []
    for _ in range(N_LAYOUTS):
        poses, walls, wall_radius, aperture = random_layout(rng)
        exact = scan(poses, walls, aperture_rad=aperture, wall_radius=wall_radius)
        fan, spacing = pymunk_fan(poses, walls, wall_radius, aperture)
        kappa = min(BODY_RADIUS_M, wall_radius) if wall_radius > 0 else BODY_RADIUS_M
        tol = tangent_disc_excess(RANGE_M, kappa, spacing / 2) + NUDGE
        rows.append((exact, fan, tol))
    return rows


def test_layouts_are_not_vacuous(comparisons):
    exact = np.concatenate([e.ravel() for e, _, _ in comparisons])
    assert len(comparisons) >= 1000
    assert exact.size > 15000
    assert np.isfinite(exact).mean() > 0.3 and np.isinf(exact).sum() > 1000  # hits and empty cones
    assert (exact[np.isfinite(exact)] < 0.02).sum() > 500  # many close contacts too


def test_analytic_is_never_farther_than_any_ray_hit(comparisons):
    for exact, fan, _ in comparisons:
        both = np.isfinite(fan)
        assert np.all(exact[both] <= fan[both] + 1e-9)


def test_analytic_is_within_derived_tolerance_of_fan(comparisons):
    worst = 0.0
    for exact, fan, tol in comparisons:
        both = np.isfinite(exact) & np.isfinite(fan)
        excess = fan[both] - exact[both]
        assert np.all(excess <= tol), (excess.max(), tol)
        if excess.size:
            worst = max(worst, float(excess.max()))
    assert worst > 0.0  # the fan is a sampling: it must sometimes be strictly farther


def test_detection_flags_agree_except_at_the_range(comparisons):
    for exact, fan, tol in comparisons:
        assert not np.any(np.isinf(exact) & np.isfinite(fan))
        missed = np.isfinite(exact) & np.isinf(fan)
        assert np.all(exact[missed] > RANGE_M - tol)


def test_pymunk_fat_segment_query_skips_caps():
    """Documents the Chipmunk behaviour that forces explicit end caps in the reference."""
    space = pymunk.Space()
    seg = pymunk.Segment(space.static_body, (0.0, 0.0), (0.1, 0.0), 0.02)
    space.add(seg)
    # The ray starts beyond the end (0.1, 0), inside the slab |y| < 0.02, and runs back nearly
    # along the wall: it enters the round cap first (~3 cm), then its line crosses the side
    # y = -0.02 at x = 0.15 - 0.016 / tan(7.3 deg) = 0.025, inside the wall's extent.
    start = np.array([0.15, -0.004])
    angle = math.radians(187.3)
    v = np.array([math.cos(angle), math.sin(angle)])
    rel = np.array([0.1, 0.0]) - start
    proj = rel @ v
    cap_hit = proj - math.sqrt(0.02**2 - (rel @ rel - proj**2))
    end = start + 0.3 * v
    info = seg.segment_query(tuple(start), tuple(end), 0.0)
    assert info.shape is not None
    assert 0.02 < cap_hit < 0.04
    assert info.alpha * 0.3 > cap_hit + 0.05  # Pymunk reports the side, not the cap
    ours = scan(np.array([[*(start - BODY_RADIUS_M * v), math.atan2(v[1], v[0])]]),
                np.array([[0.0, 0.0, 0.1, 0.0]]), bearings=(0.0,), aperture_rad=1e-9,
                wall_radius=0.02, range_m=0.3)
    assert ours[0, 0] == pytest.approx(cap_hit, abs=1e-6)
