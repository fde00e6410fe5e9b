"""The buzz-wire env's per-step geometry as compiled loops (`formation.jit`).

Scalar forms of `features.edge_crossing`, `features.roi_point`, `geometry.to_loop_frame`, `features.encode` and
the hit test (`geometry.corner_distance_sq(...).min() <= r_wire**2`): at every step they run on the few
dozen wire points near the loop, where numpy's per-call cost dominates. Same arithmetic, same
tie rules; tests/buzzwire/test_kernels.py holds each to its numpy form.
"""

from __future__ import annotations

import math

import numpy as np

from formation.jit import kernel


@kernel
def edge_crossing(u, w, index, linked, u_edge, half_width, progress):
    """`features.edge_crossing` as (found, w of the crossing): the crossing of the segment whose
    wire index is nearest `progress` (ties: the lower index) among those within the edge."""
    found = False
    best_w, best_gap = 0.0, 0
    for k in range(u.shape[0] - 1):
        if not linked[k] or (u[k] > u_edge) == (u[k + 1] > u_edge):
            continue
        w_cross = w[k] + (u_edge - u[k]) / (u[k + 1] - u[k]) * (w[k + 1] - w[k])
        if abs(w_cross) > half_width:
            continue
        gap = abs(index[k] - progress)
        if not found or gap < best_gap:
            found, best_w, best_gap = True, w_cross, gap
    return found, best_w


@kernel
def roi_point(u, w, index, linked, radius, progress, r2, extend):
    """`features.roi_point`: where the wire, followed forward from wire index `progress`, first
    leaves the disc of `radius` (the point itself if already outside; if never, the last point,
    or with `extend` where the last segment's straight continuation leaves it)."""
    rho2 = radius * radius
    start = 0
    while start < index.shape[0] and index[start] < progress:  # searchsorted, side="left"
        start += 1
    if r2[start] >= rho2:
        return u[start], w[start]
    for k in range(start, u.shape[0] - 1):
        if linked[k] and r2[k] < rho2 <= r2[k + 1]:
            return leave_circle(u[k], w[k], u[k + 1] - u[k], w[k + 1] - w[k], r2[k] - rho2)
    last = u.shape[0] - 1
    if extend and last >= 1 and linked[last - 1] and r2[last] < rho2:  # the last segment, continued
        return leave_circle(u[last], w[last], u[last] - u[last - 1], w[last] - w[last - 1], r2[last] - rho2)
    return u[last], w[last]


@kernel
def leave_circle(u0, w0, du, dw, qc):
    """`features._leave_circle`: where the ray p0 + s (du, dw), s > 0, leaves the circle, for p0
    inside it (qc = |p0|^2 - rho^2 < 0)."""
    qa = du * du + dw * dw
    qb = 2.0 * (u0 * du + w0 * dw)
    s = (-qb + math.sqrt(qb * qb - 4.0 * qa * qc)) / (2.0 * qa)
    return u0 + s * du, w0 + s * dw


@kernel
def hits_corner(u, w, diameter, length, r2_limit):
    """True if a point (u, w) in the loop frame lies within sqrt(`r2_limit`) of a corner A–D
    (`geometry.corner_distance_sq(u, w, diameter, length).min() <= r2_limit`)."""
    for k in range(u.shape[0]):
        du = abs(u[k]) - length / 2.0
        dw = abs(w[k]) - diameter / 2.0
        if du * du + dw * dw <= r2_limit:
            return True
    return False


@kernel
def to_loop_frame(xs, ys, x, y, theta):
    """`geometry.to_loop_frame`: new arrays (u, w) of the points (xs, ys) in the frame of a loop
    at (x, y, theta)."""
    cos_t, sin_t = math.cos(theta), math.sin(theta)
    u, w = np.empty(xs.shape[0]), np.empty(xs.shape[0])
    for k in range(xs.shape[0]):
        dx, dy = xs[k] - x, ys[k] - y
        u[k] = cos_t * dx + sin_t * dy
        w[k] = cos_t * dy - sin_t * dx
    return u, w


@kernel
def squared_norms(u, w):
    """(u**2 + w**2 of every point, index of the smallest: first of equal ones)."""
    r2 = np.empty(u.shape[0])
    nearest = 0
    for k in range(u.shape[0]):
        r2[k] = u[k] * u[k] + w[k] * w[k]
        if r2[k] < r2[nearest]:
            nearest = k
    return r2, nearest


@kernel
def encode_into(d_bd, d_ac, theta, phi, diameter, n_line, n_circle, n_angle, out):
    """`features.encode` into `out` (zeroed first): one-hot [d_BD | d_AC | theta | phi], an
    absent crossing (NaN) leaving its block all zeros; the bins of `line_bin`, `circle_bin`,
    `angle_bin`."""
    out[:] = 0
    if d_bd == d_bd:
        out[min(max(int(math.floor(d_bd / diameter * n_line)), 0), n_line - 1)] = 1
    if d_ac == d_ac:
        out[n_line + min(max(int(math.floor(d_ac / diameter * n_line)), 0), n_line - 1)] = 1
    out[2 * n_line + int(math.floor((theta + math.pi) / (2.0 * math.pi) * n_circle)) % n_circle] = 1
    angle = min(max(int(math.floor((phi + math.pi / 2.0) / math.pi * n_angle)), 0), n_angle - 1)
    out[2 * n_line + n_circle + angle] = 1


NO_HIT, HIT, FALLBACK = 0, 1, 2
"""`step_features` outcomes: features computed; the loop hits; no wire point near enough (the
env's `_observe` falls back to the whole wire)."""


@kernel
def step_features(near_x, near_y, n_wire, index, linked, x, y, theta, diameter, length, r2_limit, grid_r2,
                  distance_roi, extend_end):
    """`BuzzWireEnv.step`'s geometry for an attempted pose in one call, on the points of its
    neighbourhood (wire points first): the hit test, then the progress index and the raw
    features, as `_local`, `_hits`, `_observe` and `features.loop_features` compute them.

    Returns (outcome, progress, front found, w of the front crossing, back found, w of the back
    crossing, I4 u, I4 w, phi); only the outcome means anything unless it is `NO_HIT`.
    """
    u, w = to_loop_frame(near_x, near_y, x, y, theta)
    if u.shape[0] and hits_corner(u, w, diameter, length, r2_limit):
        return HIT, -1, False, 0.0, False, 0.0, 0.0, 0.0, 0.0
    if n_wire == 0:
        return FALLBACK, -1, False, 0.0, False, 0.0, 0.0, 0.0, 0.0
    u, w = u[:n_wire], w[:n_wire]
    r2, nearest = squared_norms(u, w)
    if r2[nearest] >= grid_r2:
        return FALLBACK, -1, False, 0.0, False, 0.0, 0.0, 0.0, 0.0
    progress = index[nearest]
    half_d = diameter / 2.0
    front, w_front = edge_crossing(u, w, index, linked, length / 2.0, half_d, progress)
    back, w_back = edge_crossing(u, w, index, linked, -length / 2.0, half_d, progress)
    i4u, i4w = roi_point(u, w, index, linked, distance_roi, progress, r2, extend_end)
    phi = min(max(math.atan2(i4w, i4u), -math.pi / 2.0), math.pi / 2.0)
    return NO_HIT, progress, front, w_front, back, w_back, i4u, i4w, phi
