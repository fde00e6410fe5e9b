"""The four observation features of thesis Sec. 4.5 / Fig. 4.4 and their one-hot encoding.

All geometry is done in the loop frame (u forward, w to the left; see :mod:`buzzwire.geometry`
for the corner labels). The wire is given as points ``(u[k], w[k])`` together with their wire
indices ``index[k]`` (ascending); the wire segment between array positions k and k+1 exists
only if ``index[k+1] == index[k] + 1``. Passing the whole wire (``index = arange(n)``) gives
the reference result; the env passes only the points near the loop (:mod:`buzzwire.neighbours`).

Definitions (d = diameter, t = length, rho = distance_roi):

* ``d_BD``: the wire crosses the front edge BD (the line u = +t/2, |w| <= d/2) at I1;
  ``d_BD = d/2 - w(I1)`` is the distance from B (the left end) to I1, in [0, d].
* ``d_AC``: the same for the back edge AC (u = -t/2) and its crossing I2, measured from A.
  If several wire segments cross an edge, the one whose index is nearest the progress index
  i_k is used (ties: the lower index). If none does (e.g. at the start, where the wire begins
  at the loop centre), the feature is *absent* and its one-hot block is all zeros.
* ``theta``: the loop heading in the global (camera) frame, in (-pi, pi].
* ``phi``: the direction of I4 seen from the loop centre, ``atan2(w(I4), u(I4))``, clipped to
  [-pi/2, pi/2] (the half circle ahead; positive = the wire ahead bends to the loop's left).
  I4 is where the wire, followed forward from i_k, first leaves the disc of radius rho around
  the loop centre (first segment j >= i_k with |p_j| < rho <= |p_j+1|, interpolated exactly on
  the circle). If p_ik is already outside the disc, I4 = p_ik; if the wire ends inside the
  disc, I4 = the wire's last point (``roi_end='last_point'``, the default) or, with
  ``roi_end='extended'``, the point where the wire's last segment, continued straight on,
  leaves the disc (so phi keeps reading the wire's direction up to the end, instead of the
  direction of a point that comes ever closer and swings with the loop's lateral offset).

Encodings: ``line_bin = clip(floor(dist / d * n_line), 0, n_line - 1)``;
``circle_bin = floor((theta + pi) / (2 pi) * n_circle) mod n_circle``;
``angle_bin = clip(floor((phi + pi/2) / pi * n_angle), 0, n_angle - 1)``.
The observation is the concatenation [d_BD | d_AC | theta | phi] of the four one-hot blocks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from buzzwire import kernels


class LoopFeatures(NamedTuple):
    """Raw (un-encoded) feature values of one loop pose."""

    d_bd: float | None
    """Distance from B to the front-edge crossing I1, or None if the wire does not cross BD."""
    d_ac: float | None
    """Distance from A to the back-edge crossing I2, or None if the wire does not cross AC."""
    theta: float
    """Loop heading in the global frame, rad, (-pi, pi]."""
    phi: float
    """Direction of I4 in the loop frame, rad, [-pi/2, pi/2]."""
    roi_point: tuple[float, float]
    """I4 in the loop frame (u, w), for rendering."""


def linked_segments(index: np.ndarray) -> np.ndarray:
    """Bool mask over consecutive array positions: True where a wire segment joins k and k+1."""
    return index[1:] == index[:-1] + 1


def edge_crossing(
    u: np.ndarray,
    w: np.ndarray,
    index: np.ndarray,
    linked: np.ndarray,
    u_edge: float,
    half_width: float,
    progress: int,
) -> float | None:
    """Lateral coordinate w of the wire's crossing with the edge u = ``u_edge``, |w| <= ``half_width``.

    A segment crosses the edge's line when its end points lie on different sides of it
    (u > u_edge versus u <= u_edge); the crossing is interpolated linearly. Returns None if no
    segment crosses the edge itself; with several, the segment whose wire index is nearest
    ``progress`` wins (ties: the lower index). ``linked`` is :func:`linked_segments` of ``index``.
    """
    ahead = u > u_edge
    found = ((ahead[1:] != ahead[:-1]) & linked).nonzero()[0]
    if found.size == 0:
        return None
    u0, u1 = u[found], u[found + 1]
    w0 = w[found]
    w_cross = w0 + (u_edge - u0) / (u1 - u0) * (w[found + 1] - w0)
    inside = np.abs(w_cross) <= half_width
    if found.size == 1:
        return float(w_cross[0]) if inside[0] else None
    if not inside.any():
        return None
    found, w_cross = found[inside], w_cross[inside]
    best = int(np.argmin(np.abs(index[found] - progress)))
    return float(w_cross[best])


def roi_point(
    u: np.ndarray,
    w: np.ndarray,
    index: np.ndarray,
    linked: np.ndarray,
    radius: float,
    progress: int,
    r2: np.ndarray | None = None,
    extend: bool = False,
) -> tuple[float, float]:
    """I4: where the wire, followed forward from wire index ``progress``, leaves the disc of ``radius``.

    ``progress`` must be one of ``index``; ``r2`` (optional) is u**2 + w**2; ``extend``: the
    ``roi_end='extended'`` fallback. See the module docstring for the fallbacks.
    """
    if r2 is None:
        r2 = u * u + w * w
    rho2 = radius * radius
    start = int(np.searchsorted(index, progress))
    if r2[start] >= rho2:
        return float(u[start]), float(w[start])
    outside = r2[start:] >= rho2
    leaving = (outside[1:] > outside[:-1]) & linked[start:]
    found = leaving.nonzero()[0]
    if found.size == 0:
        if extend and len(u) >= 2 and linked[-1] and r2[-1] < rho2:  # the last segment, continued
            return _leave_circle(u[-1], w[-1], u[-1] - u[-2], w[-1] - w[-2], r2[-1] - rho2)
        return float(u[-1]), float(w[-1])
    k = start + int(found[0])
    return _leave_circle(u[k], w[k], u[k + 1] - u[k], w[k + 1] - w[k], r2[k] - rho2)


def _leave_circle(u0: float, w0: float, du: float, dw: float, qc: float) -> tuple[float, float]:
    """Where the ray p0 + s (du, dw), s > 0, leaves the circle, for p0 inside it (qc = |p0|^2 - rho^2 < 0):
    the positive root of |p0 + s d|^2 = rho^2 (for a segment d = p1 - p0 with p1 on or outside the
    circle it lies in (0, 1])."""
    qa = du * du + dw * dw
    qb = 2.0 * (u0 * du + w0 * dw)
    s = (-qb + math.sqrt(qb * qb - 4.0 * qa * qc)) / (2.0 * qa)
    return float(u0 + s * du), float(w0 + s * dw)


def loop_features(
    u: np.ndarray,
    w: np.ndarray,
    index: np.ndarray,
    *,
    theta: float,
    progress: int,
    diameter: float,
    length: float,
    distance_roi: float,
    linked: np.ndarray | None = None,
    r2: np.ndarray | None = None,
    roi_end: str = "last_point",
) -> LoopFeatures:
    """Raw features of a loop whose frame gives the wire points (u, w); see the module docstring.

    ``linked`` (:func:`linked_segments` of ``index``) and ``r2`` (u**2 + w**2) may be passed in
    when already known.
    """
    if linked is None:
        linked = linked_segments(index)
    half_d = diameter / 2.0
    if r2 is None:
        r2 = u * u + w * w
    # the compiled forms of edge_crossing and roi_point (buzzwire.kernels; equal, tested)
    front, w_front = kernels.edge_crossing(u, w, index, linked, length / 2.0, half_d, progress)
    back, w_back = kernels.edge_crossing(u, w, index, linked, -length / 2.0, half_d, progress)
    i4 = kernels.roi_point(u, w, index, linked, distance_roi, progress, r2, roi_end == "extended")
    phi = min(max(math.atan2(i4[1], i4[0]), -math.pi / 2.0), math.pi / 2.0)
    return LoopFeatures(
        d_bd=half_d - w_front if front else None,
        d_ac=half_d - w_back if back else None,
        theta=theta,
        phi=phi,
        roi_point=i4,
    )


def line_bin(distance: float, diameter: float, n_bins: int) -> int:
    """Bin of a distance along an edge of length ``diameter`` split into ``n_bins`` equal segments."""
    return min(max(int(math.floor(distance / diameter * n_bins)), 0), n_bins - 1)


def circle_bin(theta: float, n_bins: int) -> int:
    """Bin of an angle on the full circle, bin 0 starting at -pi."""
    return int(math.floor((theta + math.pi) / (2.0 * math.pi) * n_bins)) % n_bins


def angle_bin(phi: float, n_bins: int) -> int:
    """Bin of an angle in [-pi/2, pi/2] split into ``n_bins`` equal segments."""
    return min(max(int(math.floor((phi + math.pi / 2.0) / math.pi * n_bins)), 0), n_bins - 1)


def encode(
    features: LoopFeatures,
    *,
    diameter: float,
    n_enc_line: int,
    n_enc_circle: int,
    n_enc_angle: int,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """One-hot observation [d_BD | d_AC | theta | phi] (int8), written into ``out`` if given."""
    size = 2 * n_enc_line + n_enc_circle + n_enc_angle
    if out is None:
        out = np.zeros(size, dtype=np.int8)
    nan = math.nan
    kernels.encode_into(nan if features.d_bd is None else features.d_bd,
                        nan if features.d_ac is None else features.d_ac,
                        features.theta, features.phi, diameter, n_enc_line, n_enc_circle, n_enc_angle, out)
    return out
