"""Error measures of each follower w.r.t. the robot in front: ground truth and from IR readings.

State of SPEC §5: distance error = centre-to-centre distance - optimal distance, angular error =
bearing of the robot in front relative to the follower's heading, in (-pi, pi], + = left (CCW).
``absolute_errors`` computes them from poses (ground truth, the poster's Fig. 2);
``estimate_from_readings`` estimates them from the 8 proximity distances alone with estimator v2
(geometric inversion of the cone model, docs/sensors.md); ``embedded/estimator.py`` is the
stdlib twin, held to 1e-12 by a parity test. The env runs the stdlib twin per follower (plain
floats beat ~60 small numpy calls for a handful of followers); this vectorised form is the
batch reference used by the accuracy benchmark and the parity tests.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from formation.physics.kinematics import wrap_angle
from formation.sensors.proximity import APERTURE_RAD, BODY_RADIUS_M, IR_BEARINGS_RAD, RANGE_M

FRONT_SENSORS = (0, 1, 2, 5, 6, 7)
"""Sensors used by the estimator: ps3/ps4 face backwards, where the follower behind is."""
TOLERANCE = 1e-9
"""Slack in m of the geometric acceptance tests (same as embedded.estimator.TOLERANCE)."""
_EDGE_J = np.array([0.0, 0.0, 1.0, 1.0])
_EDGE_K = np.array([0.0, 1.0, 0.0, 1.0])
"""Type combinations per pair (1 = edge type, 0 = centre type, for j and k), in embedded/'s order."""
_CENTRE_J = 1.0 - _EDGE_J
_CENTRE_K = 1.0 - _EDGE_K
_SIDES = np.array([1.0, -1.0])
"""Intersection points: the one left of A -> B (the outer one for a pair) first."""


def absolute_errors(poses: np.ndarray, optimal_distance: float) -> tuple[np.ndarray, np.ndarray]:
    """Ground-truth (distance_error, angular_error), each (N-1,), of followers 1..N-1.

    Args:
        poses: (N, 3) poses ``(x, y, heading)``; robot i >= 1 follows robot i - 1.
        optimal_distance: centre-to-centre distance in m at which the distance error is 0.
    """
    poses = np.asarray(poses, dtype=np.float64)
    delta = poses[:-1, :2] - poses[1:, :2]  # follower -> robot in front
    distance = np.hypot(delta[:, 0], delta[:, 1])
    bearing = wrap_angle(np.arctan2(delta[:, 1], delta[:, 0]) - poses[1:, 2])
    return distance - optimal_distance, bearing


@dataclass(frozen=True)
class _Geometry:
    """Sensor constants of one (bearings, radius, aperture, use) as complex numbers x + iy.

    Per-pair arrays are (P, 1) so that they broadcast against the combinations axis (C,).
    """

    body_radius: float
    """Body radius in m."""
    cos_half: float
    """cos(aperture / 2)."""
    use: np.ndarray
    """Used sensor columns."""
    o: np.ndarray
    """(len(use),) apexes of the used sensors, m."""
    u: np.ndarray
    """(len(use),) unit axes of the used sensors."""
    j: np.ndarray
    """(P,) first sensor (smaller bearing) of each adjacent pair."""
    k: np.ndarray
    """(P,) second sensor of each adjacent pair."""
    oj: np.ndarray
    """Apex of j."""
    uj_conj: np.ndarray
    """Conjugate axis of j (rotates into j's frame)."""
    vj: np.ndarray
    """Edge ray of j towards k (bearing + aperture / 2)."""
    ok: np.ndarray
    """Apex of k."""
    uk_conj: np.ndarray
    """Conjugate axis of k."""
    vk: np.ndarray
    """Edge ray of k towards j (bearing - aperture / 2)."""

    @property
    def n_pairs(self) -> int:
        """Number of adjacent pairs."""
        return len(self.j)


@lru_cache(maxsize=32)
def _geometry(bearings: tuple[float, ...], body_radius: float, aperture_rad: float,
              use: tuple[int, ...]) -> _Geometry:
    if not 0.0 < aperture_rad < math.pi:
        raise ValueError(f"aperture_rad must be in (0, pi), got {aperture_rad}")
    half = 0.5 * aperture_rad
    order = sorted(use, key=lambda s: bearings[s])
    j = [order[i] for i in range(len(order) - 1)]
    k = [order[i + 1] for i in range(len(order) - 1)]

    def unit(angle: float) -> complex:
        return complex(math.cos(angle), math.sin(angle))

    def col(values: list[complex]) -> np.ndarray:
        return np.array(values, dtype=np.complex128).reshape(-1, 1)

    return _Geometry(
        body_radius=body_radius,
        cos_half=math.cos(half),
        use=np.array(use, dtype=np.intp),
        o=np.array([body_radius * unit(bearings[s]) for s in use], dtype=np.complex128),
        u=np.array([unit(bearings[s]) for s in use], dtype=np.complex128),
        j=np.array(j, dtype=np.intp),
        k=np.array(k, dtype=np.intp),
        oj=col([body_radius * unit(bearings[s]) for s in j]),
        uj_conj=col([unit(-bearings[s]) for s in j]),
        vj=col([unit(bearings[s] + half) for s in j]),
        ok=col([body_radius * unit(bearings[s]) for s in k]),
        uk_conj=col([unit(-bearings[s]) for s in k]),
        vk=col([unit(bearings[s] - half) for s in k]),
    )


def estimate_from_readings(
    distances: np.ndarray,
    *,
    optimal_distance: float,
    bearings: Sequence[float] | np.ndarray = IR_BEARINGS_RAD,
    body_radius: float = BODY_RADIUS_M,
    range_m: float = RANGE_M,
    use: Sequence[int] = FRONT_SENSORS,
    aperture_rad: float = APERTURE_RAD,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Estimated (distance_error, angular_error, lost), each (F,), from (F, K) sensor distances.

    Estimator v2 (docs/sensors.md; ``embedded/estimator.py`` states it step by step, parity 1e-12):
    the centre of the robot in front is where the constraint circles of two adjacent sensors
    that both see it intersect (centre inside the cone: ``|c - o_k| = d_k + r``; outside: the
    cone's facing edge ray enters the disc at ``d_k``), the first consistent candidate of the pair
    with the smallest ``d_j + d_k``; otherwise it is on the axis of the nearest sensor,
    ``c = o_k + (d_k + r) u_k``. ``lost`` = no sensor in ``use`` sees anything (both errors 0.0).
    ``aperture_rad`` must be the scan's cone angle. ``range_m`` is unused by the geometry
    (readings beyond it are already ``inf``) and kept for the pinned signature.
    """
    del range_m
    g = _geometry(tuple(float(b) for b in bearings), float(body_radius), float(aperture_rad), tuple(use))
    d = np.asarray(distances, dtype=np.float64)
    n = d.shape[0]
    rows = np.arange(n)
    r = g.body_radius
    finite = np.isfinite(d)
    front = d[:, g.use]
    k_near = np.argmin(front, axis=1)  # first of equal readings, as embedded/
    lost = ~finite[:, g.use].any(axis=1)
    seen = np.where(finite, d, 0.0)
    centre = g.o[k_near] + (seen[:, g.use][rows, k_near] + r) * g.u[k_near]  # axis fallback
    if g.n_pairs:
        dj, dk = seen[:, g.j, None], seen[:, g.k, None]  # (F, P, 1) against combinations (C,)
        a_off = _EDGE_J * dj * g.vj  # A - o_j: circle centre of j (apex, or its edge-ray hit)
        b_off = _EDGE_K * dk * g.vk
        a_pt = g.oj + a_off
        ab = g.ok + b_off - a_pt  # B - A
        ra = r + _CENTRE_J * dj
        rb = r + _CENTRE_K * dk
        length = np.abs(ab)
        ok = finite[:, g.j, None] & finite[:, g.k, None] & (length > 0.0)
        length = np.where(ok, length, 1.0)
        along = (ra * ra - rb * rb + length * length) / (2.0 * length)
        h2 = ra * ra - along * along
        ok &= h2 >= -TOLERANCE * ra
        h = np.sqrt(np.maximum(h2, 0.0))
        rel = (ab / length)[..., None] * (along[..., None] + 1j * h[..., None] * _SIDES)  # c - A
        rel_b = rel - ab[..., None]  # c - B
        valid = ok[..., None] & _accepts((rel + a_off[..., None]) * g.uj_conj[..., None], rel * g.vj.conj()[..., None],
                          _EDGE_J[:, None], 1.0, g.cos_half)
        valid &= _accepts((rel_b + b_off[..., None]) * g.uk_conj[..., None], rel_b * g.vk.conj()[..., None],
                          _EDGE_K[:, None], -1.0, g.cos_half)
        flat = valid.reshape(n, g.n_pairs, -1)
        pair_ok = flat.any(axis=2)
        sums = np.where(pair_ok, d[:, g.j] + d[:, g.k], np.inf)
        best = np.argmin(sums, axis=1)
        first = np.argmax(flat[rows, best], axis=1)
        pair_centre = (a_pt[..., None] + rel).reshape(n, g.n_pairs, -1)[rows, best, first]
        centre = np.where(pair_ok[rows, best], pair_centre, centre)
    distance_error = np.where(lost, 0.0, np.abs(centre) - optimal_distance)
    angular_error = np.where(lost, 0.0, np.angle(centre))
    return distance_error, angular_error, lost


def _accepts(in_frame: np.ndarray, along_edge: np.ndarray, edge: np.ndarray, side: float,
             cos_half: float) -> np.ndarray:
    """Type condition of one sensor of each pair (embedded/estimator.py ``_accepts``).

    ``in_frame`` = (c - o) rotated into the sensor's frame, ``along_edge`` = (c - hit point)
    rotated into the edge ray's frame; ``edge`` selects the edge-type test per combination.
    """
    x = in_frame.real
    cone = cos_half * np.abs(in_frame)
    inside = x >= cone - TOLERANCE
    outside = (in_frame.imag * side > 0.0) & (x <= cone + TOLERANCE) & (along_edge.real >= -TOLERANCE)
    return np.where(edge, outside, inside)
