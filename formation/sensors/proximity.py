"""IR proximity sensors as circular-sector cones: all sensors of all robots in one numpy pass.

Model (SPEC §3, docs/sensors.md): sensor ``k`` of a robot sits on the body surface at bearing
``bearings[k]`` (CCW from the heading) and looks outwards along that bearing. Its field of view is a
circular sector with apex at the sensor, half-angle ``aperture_rad / 2`` and radius ``range_m``.
The reading is the distance from the apex to the nearest point of any other robot (a disc of
``body_radius``) or wall (a segment, or a capsule when ``wall_radius > 0``) inside the sector, and
``inf`` when there is none. A robot never senses itself.

Geometry (exact, no ray sampling), with the target in the sensor's frame:
* disc: if the direction to the centre is inside the cone the nearest point is ``|c - o| - r``;
  otherwise it is the first hit of the edge ray on the centre's side (the other edge ray is
  farther in angle and so farther in distance);
* segment: the cone (half-angle < 90 deg) is the intersection of two half-planes through the apex,
  which clip the segment's parameter to an interval; the distance along a segment is a convex
  quadratic in its parameter, so the constrained nearest point is the unconstrained foot parameter
  clamped into that interval;
* capsule (segment with radius): its two end discs plus its two sides offset by the radius.

The constants below mirror ``formation.physics.epuck`` (pinned in docs/architecture.md); they are
defined here only so this module does not depend on the physics branch while both are written.
"""

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from formation.physics.epuck import BODY_RADIUS_M, IR_BEARINGS_RAD  # the pinned constants

IR_BEARINGS_DEG = tuple(math.degrees(b) for b in IR_BEARINGS_RAD)
RANGE_M = 0.15
APERTURE_RAD = math.radians(70.0)
"""Default full cone angle (70 deg): see docs/sensors.md for why."""

_DEFAULT_BEARING_UNITS = np.exp(1j * np.asarray(IR_BEARINGS_RAD))


@lru_cache(maxsize=64)
def _self_mask(n_robots: int, n_sensors: int) -> np.ndarray:
    """Mask (n_robots, n_robots * n_sensors): True where disc ``t`` is the robot of sensor ``s``."""
    mask = np.repeat(np.eye(n_robots, dtype=bool), n_sensors, axis=1)
    mask.flags.writeable = False
    return mask


def _bearing_units(bearings: Sequence[float] | np.ndarray) -> np.ndarray:
    if bearings is IR_BEARINGS_RAD:
        return _DEFAULT_BEARING_UNITS
    return np.exp(1j * np.asarray(bearings, dtype=np.float64))


@lru_cache(maxsize=16)
def _edge_turns(half_turn: complex) -> np.ndarray:
    """(2, 1, 1) factors turning a conjugate axis into the conjugate inward normals of the left
    and right edge lines: conj(axis * e^{+i half} * -i) and conj(axis * e^{-i half} * +i)."""
    turns = np.array([1j * half_turn.conjugate(), -1j * half_turn]).reshape(2, 1, 1)
    turns.flags.writeable = False
    return turns


@lru_cache(maxsize=16)
def _wall_terms(raw: bytes, wall_radius: float) -> tuple[np.ndarray, ...]:
    """Per-wall constants, cached on the wall bytes (walls are usually static).

    Returns end-cap disc centres (2W,) (empty for thin walls), and for the (offset) sides:
    starts A, edges e = B - A, minus the edges, and the foot factor -conj(e) / |e|^2.
    """
    walls = np.frombuffer(raw, dtype=np.float64).reshape(-1, 4)
    starts = walls[:, 0] + 1j * walls[:, 1]
    edges = (walls[:, 2] + 1j * walls[:, 3]) - starts
    if np.any(edges == 0):
        raise ValueError("walls must have non-zero length")
    caps = np.zeros(0, dtype=np.complex128)
    if wall_radius > 0.0:  # a capsule = its two end discs + its two sides offset by the radius
        caps = np.concatenate((starts, starts + edges))
        shift = (1j * wall_radius) * edges / np.abs(edges)
        starts = np.concatenate((starts + shift, starts - shift))
        edges = np.concatenate((edges, edges))
    terms = (caps, starts, edges, -edges, -np.conj(edges) / (edges * np.conj(edges)).real)
    for a in terms:
        a.flags.writeable = False
    return terms


def _cone_vs_discs(
    origins: np.ndarray,
    axes_conj: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray | float,
    half_turn: complex,
) -> np.ndarray:
    """Signed distance (T, S) from each sensor apex to the nearest point of each disc in its cone.

    ``half_turn`` is ``exp(1j * half_angle)``. The cone is not cut at the range and the result is
    not clamped at 0 (negative = apex inside the disc): the caller does both after reducing.
    """
    local = (centres[:, None] - origins[None, :]) * axes_conj[None, :]
    right = local * half_turn  # centre seen from the right edge ray, mirrored below
    left = local * half_turn.conjugate()  # centre seen from the left edge ray
    # Mirror the centre onto the left side (the cone is symmetric): (p, q) = projection on and
    # distance from the nearer edge ray, q <= 0 when the centre direction is inside the cone.
    p = np.maximum(left.real, right.real)
    q = np.maximum(left.imag, np.negative(right.imag))
    p = np.where(q <= 0.0, np.abs(local), p)  # inside: the nearest point is on the centre line
    q = np.maximum(q, 0.0, out=q)
    half_chord = np.sqrt(radii * radii - q * q)  # nan where the edge ray misses the disc
    near = p - half_chord
    return np.where(p + half_chord >= 0.0, near, np.inf)  # far end behind the apex: not seen


def _cone_vs_segments(
    origins: np.ndarray,
    inward_conj: np.ndarray,
    starts: np.ndarray,
    edges: np.ndarray,
    neg_edges: np.ndarray,
    foot_factor: np.ndarray,
) -> np.ndarray:
    """Distance (W, S) from each sensor apex to the nearest point of each segment in its cone.

    ``inward_conj`` (2, 1, S) holds the conjugate inward normals of each cone's two edge lines,
    so ``Re(inward_conj * v)`` is the dot product ``n . v``. The cone (half-angle < 90 deg) is the
    intersection of the two half-planes ``n . (x - o) >= 0``; each clips the parameter ``t`` of
    ``A + t (B - A)`` to a half-line. The range is not applied here.
    """
    rel = starts[:, None] - origins[None, :]  # A - o, (W, S)
    offset = (inward_conj * rel).real  # n . (A - o), (2, W, S)
    slope = (inward_conj * neg_edges[:, None]).real  # -n . (B - A)
    bound = offset / slope  # t where the segment crosses the edge line (+-inf or nan if parallel)
    is_lower = slope <= 0.0  # entering the half-plane: t >= bound (parallel: vacuous or empty)
    lo_pair = np.where(is_lower, bound, -np.inf)
    hi_pair = np.where(is_lower, np.inf, bound)
    lo = np.fmax(np.fmax(lo_pair[0], lo_pair[1]), 0.0)  # fmax: nan (on the edge line) is vacuous
    hi = np.fmin(np.fmin(hi_pair[0], hi_pair[1]), 1.0)
    foot = (rel * foot_factor[:, None]).real  # unconstrained nearest parameter
    t = np.minimum(np.maximum(foot, lo), hi)  # convex in t: clamp the foot into [lo, hi]
    dist = np.abs(rel + t * edges[:, None])
    return np.where(lo <= hi, dist, np.inf)


def scan(
    poses: np.ndarray,
    walls: np.ndarray,
    *,
    body_radius: float = BODY_RADIUS_M,
    bearings: Sequence[float] | np.ndarray = IR_BEARINGS_RAD,
    range_m: float = RANGE_M,
    aperture_rad: float = APERTURE_RAD,
    wall_radius: float = 0.0,
) -> np.ndarray:
    """Distances (R, K) from every sensor to the nearest robot or wall point inside its cone.

    Args:
        poses: (R, 3) robot poses ``(x, y, heading)`` in m, m, rad.
        walls: (W, 4) wall segments ``(x0, y0, x1, y1)`` in m, each of non-zero length; W may be 0.
        body_radius: robot disc radius in m; sensors sit on this circle.
        bearings: (K,) sensor bearings in rad, CCW from the heading.
        range_m: cone radius in m, measured from the sensor.
        aperture_rad: full cone angle in rad, in (0, pi).
        wall_radius: wall half-thickness in m (a Pymunk ``Segment`` radius); 0 = thin segments.

    Returns:
        (R, K) float64 distances in m from each sensor to the nearest sensed point, ``inf`` where
        nothing is inside the cone. A sensor whose apex lies inside another robot reads 0.

    Thin walls that no robot centre comes within ``body_radius + range_m`` of (a bounding-box test)
    are skipped: they could only give readings beyond the range. The result is bit for bit the
    one of ``_scan(..., cull=False)``, which evaluates every wall (tests/perf checks this).
    """
    return _scan(poses, walls, body_radius, bearings, range_m, aperture_rad, wall_radius, True)


def _near_walls(poses: np.ndarray, boxes: tuple[tuple[float, float, float, float], ...]) -> list[int] | None:
    """Indices of the walls whose grown bounding box holds a robot centre, or None for all walls.

    Plain Python floats: for a few robots and walls this is several times cheaper than numpy.
    """
    points = poses[:, 0:2].tolist()
    near = [
        w for w, (lo_x, lo_y, hi_x, hi_y) in enumerate(boxes)
        if any(lo_x <= x <= hi_x and lo_y <= y <= hi_y for x, y in points)
    ]
    return None if len(near) == len(boxes) else near


@lru_cache(maxsize=16)
def _wall_boxes(raw: bytes, reach: float) -> tuple[tuple[float, float, float, float], ...]:
    """Bounding boxes (min x, min y, max x, max y) of the walls grown by ``reach`` (cached)."""
    walls = np.frombuffer(raw, dtype=np.float64).reshape(-1, 4).tolist()
    return tuple(
        (min(x0, x1) - reach, min(y0, y1) - reach, max(x0, x1) + reach, max(y0, y1) + reach)
        for x0, y0, x1, y1 in walls
    )


_CULL_MARGIN_M = 1e-9
"""Extra reach of the wall culling test, far above the rounding error of the distances."""


def _scan(
    poses: np.ndarray,
    walls: np.ndarray,
    body_radius: float,
    bearings: Sequence[float] | np.ndarray,
    range_m: float,
    aperture_rad: float,
    wall_radius: float,
    cull: bool,
) -> np.ndarray:
    """`scan`; ``cull=False`` evaluates every wall (the plain reference of the culled pass)."""
    poses = np.asarray(poses, dtype=np.float64)
    walls = np.ascontiguousarray(walls, dtype=np.float64)
    bad_walls = walls.size and (walls.ndim != 2 or walls.shape[1] != 4)
    if poses.ndim != 2 or poses.shape[1] != 3 or bad_walls:
        raise ValueError(f"expected poses (R, 3), walls (W, 4); got {poses.shape}, {walls.shape}")
    n_robots = poses.shape[0]
    units = _bearing_units(bearings)
    n_sensors = units.shape[0]
    if n_robots == 0:
        return np.empty((0, n_sensors))
    half_turn = complex(math.cos(0.5 * aperture_rad), math.sin(0.5 * aperture_rad))

    centres = poses[:, 0] + 1j * poses[:, 1]
    axes = np.exp(1j * poses[:, 2])[:, None] * units  # (R, K) unit sensor axes
    origins = (centres[:, None] + body_radius * axes).ravel()  # sensor apexes, sensor s = r * K + k
    axes_conj = axes.conjugate().ravel()
    raw = walls.tobytes()
    caps, starts, edges, neg_edges, foot_factor = _wall_terms(raw, wall_radius)
    if cull and starts.size and wall_radius == 0.0:
        near = _near_walls(poses, _wall_boxes(raw, body_radius + range_m + _CULL_MARGIN_M))
        if near is not None:
            starts, edges, neg_edges, foot_factor = starts[near], edges[near], neg_edges[near], foot_factor[near]

    with np.errstate(invalid="ignore", divide="ignore"):
        if caps.size:
            discs = np.concatenate((centres, caps))
            radii = np.full((discs.shape[0], 1), wall_radius)
            radii[:n_robots] = body_radius
        else:
            discs, radii = centres, body_radius
        dist = _cone_vs_discs(origins, axes_conj, discs, radii, half_turn)
        np.putmask(dist[:n_robots], _self_mask(n_robots, n_sensors), np.inf)
        nearest = dist.min(axis=0)
        if starts.size:
            inward_conj = _edge_turns(half_turn) * axes_conj
            seg = _cone_vs_segments(origins, inward_conj, starts, edges, neg_edges, foot_factor)
            np.minimum(nearest, seg.min(axis=0), out=nearest)
    np.maximum(nearest, 0.0, out=nearest)
    nearest[nearest > range_m] = np.inf
    return nearest.reshape(n_robots, n_sensors)


def activation(distances: np.ndarray, range_m: float = RANGE_M) -> np.ndarray:
    """Normalised activation ``1 - d / range_m`` (1 = touching, 0 = nothing; ``inf`` maps to 0)."""
    return np.maximum(1.0 - np.asarray(distances, dtype=np.float64) / range_m, 0.0)
