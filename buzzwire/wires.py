"""Wire sets of thesis App. B, the end walls, the fixed validation set and named wires.

A wire is an (n, 2) float64 array of points in the order the loop meets them, starting at the
origin. Randomness comes only from the ``numpy.random.Generator`` passed in.

Rotation range. App. B rotates every wire by a random angle alpha without giving its range.
We draw ``alpha ~ U[-pi/4, pi/4]`` (:data:`MAX_ROTATION_RAD`): the corner wires' legs run at
+-45 deg to their baseline, so every leg of a rotated wire then heads somewhere in [-90, +90] deg,
i.e. the wire always runs "left to right" as on the physical set-up (the arm stands in front
of a wire spanned between two stands) and never folds back towards the start, while the loop
still meets every heading of that half plane, so the heading feature theta is exercised.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

WIRE_SETS = ("sine", "corner", "switched")
"""Names accepted by :func:`sample_wire`."""

MAX_ROTATION_RAD = math.pi / 4.0
"""Half-width of the uniform range of the random wire rotation alpha (see module docstring)."""

VALIDATION_SEED = 20201124
"""Seed of the fixed validation set (any constant works; this one is the public repo's date)."""


def rotate(points: np.ndarray, alpha: float) -> np.ndarray:
    """Points rotated as eq. B.6: [x', y'] = [[cos a, sin a], [-sin a, cos a]] [x, y]."""
    cos_a, sin_a = math.cos(alpha), math.sin(alpha)
    x, y = points[:, 0], points[:, 1]
    return np.column_stack((cos_a * x + sin_a * y, -sin_a * x + cos_a * y))


def sine_shape(goal: float, n_points: int, amplitude: float, frequency: float) -> np.ndarray:
    """Unrotated sine wire (eqs. B.1-B.2): x equidistant over [0, goal], y = a sin(2 pi f x)."""
    x = np.linspace(0.0, goal, n_points)
    return np.column_stack((x, amplitude * np.sin(2.0 * math.pi * frequency * x)))


def corner_shape(goal: float, n_points: int, sign: float) -> np.ndarray:
    """Unrotated two-corner wire (eqs. B.3-B.5): y = b g(x), b = ``sign`` in {-1, +1}."""
    x = np.linspace(0.0, goal, n_points)
    g = np.where(x <= goal / 4.0, -x, np.where(x <= 3.0 * goal / 4.0, x - goal / 2.0, goal - x))
    return np.column_stack((x, sign * g))


def sample_wire(
    rng: np.random.Generator,
    wire_set: str = "switched",
    *,
    goal: float = 100.0,
    n_points: int = 1000,
    amp_max: float = 10.0,
    n_waves_max: float = 2.0,
    percent_sine: float = 0.5,
    max_rotation: float = MAX_ROTATION_RAD,
) -> np.ndarray:
    """One random wire of ``wire_set``: 'sine', 'corner', or 'switched' (sine with probability
    ``percent_sine``, else corner), rotated by alpha ~ U[-max_rotation, max_rotation].

    Sine: a ~ U[-amp_max, amp_max], f ~ U[1/goal, n_waves_max/goal]. Corner: b = +-1 equally likely.
    """
    if wire_set not in WIRE_SETS:
        raise ValueError(f"wire_set must be one of {WIRE_SETS}, got {wire_set!r}")
    kind = wire_set
    if wire_set == "switched":
        kind = "sine" if rng.random() < percent_sine else "corner"
    if kind == "sine":
        amplitude = rng.uniform(-amp_max, amp_max)
        frequency = rng.uniform(1.0 / goal, n_waves_max / goal)
        shape = sine_shape(goal, n_points, amplitude, frequency)
    else:
        shape = corner_shape(goal, n_points, 1.0 if rng.random() < 0.5 else -1.0)
    return rotate(shape, rng.uniform(-max_rotation, max_rotation))


def validation_wires(
    n: int, seed: int = VALIDATION_SEED, *, wire_set: str = "switched", **params: float
) -> list[np.ndarray]:
    """The fixed validation set: ``n`` wires drawn by :func:`sample_wire` from ``default_rng(seed)``.

    ``params`` are :func:`sample_wire`'s keywords (goal, n_points, amp_max, n_waves_max, percent_sine).
    The same (n, seed, params) always gives the same wires, and a shorter set is a prefix of a longer one.
    """
    rng = np.random.default_rng(seed)
    return [sample_wire(rng, wire_set, **params) for _ in range(n)]


def end_walls(wire: np.ndarray, n_elements: int, gap: float, half_length: float) -> np.ndarray:
    """(n_elements, 2) points of the two walls closing the wire's ends (n_elements // 2 each).

    Each wall is a straight segment of length 2 ``half_length`` perpendicular to the wire's end
    direction, centred on the wire's axis ``gap`` beyond the end point (behind the start, past
    the end). ``n_elements == 0`` gives no walls.
    """
    if n_elements == 0:
        return np.empty((0, 2))
    per_wall = n_elements // 2
    if per_wall < 2:
        raise ValueError(f"n_ele_wall must be 0 or >= 4, got {n_elements}")
    offsets = np.linspace(-half_length, half_length, per_wall)
    walls = []
    for end, neighbour in ((wire[0], wire[1]), (wire[-1], wire[-2])):
        outward = end - neighbour
        outward = outward / np.linalg.norm(outward)
        normal = np.array((-outward[1], outward[0]))
        walls.append(end + gap * outward + offsets[:, None] * normal)
    return np.concatenate(walls)


def resample_polyline(vertices: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` (or slightly less) of arc length along a polyline, both ends included."""
    seg = np.linalg.norm(np.diff(vertices, axis=0), axis=1)
    arc = np.concatenate(([0.0], np.cumsum(seg)))
    s = np.linspace(0.0, arc[-1], int(math.ceil(arc[-1] / spacing)) + 1)
    return np.column_stack((np.interp(s, arc, vertices[:, 0]), np.interp(s, arc, vertices[:, 1])))


FOUR_LEFT_CORNERS_VERTICES = np.array(
    [(0.0, 0.0), (15.0, 0.0), (15.0, 20.0), (-20.0, 20.0), (-20.0, -20.0), (100.0, -20.0)]
)
"""East 15, north 20, west 35, south 40, east 120: four 90 deg left corners, an outward spiral.

Parallel legs are >= 20 apart (twice the default loop diameter) and the last leg passes 20 below
the start wall; its end (100, -20) is 102 from the start, so the default goal of 100 lies on it.
"""


def four_left_corners(spacing: float = 0.1) -> np.ndarray:
    """The evaluation wire of thesis Sec. 5.3: four consecutive 90 deg left corners (not in any set)."""
    return resample_polyline(FOUR_LEFT_CORNERS_VERTICES, spacing)


WIRES: dict[str, Callable[[], np.ndarray]] = {"four_left_corners": four_left_corners}
"""Named wires, for ``reset(options={"wire": WIRES[name]()})`` or ``wire_set=name``."""
