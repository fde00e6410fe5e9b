"""Exploring starts: training episodes that begin somewhere along the wire, not at its start.

Every training episode normally starts at the wire's first point, so the states near the
finish are seen once per episode at most. With ``run.exploring_starts: p`` a training episode
(after the first) starts, with probability p, at a wire point drawn uniformly before the goal,
the loop offset sideways and turned against the wire's local heading by uniform amounts
(``run.start_lateral``, ``run.start_heading``); with ``run.start_window`` the point is drawn
among those at most that far (arc length) before the goal instead, a reverse curriculum in
the manner of Florensa et al. 2017, "Reverse curriculum generation"; a drawn pose that hits is drawn again, and
after ``ATTEMPTS`` misses the episode starts at the origin as usual. Validation and selection
always start at the origin (Sutton & Barto, Sec. 5.3, "exploring starts"); ``buzzwire eval
--wire finish:N`` draws its start poses here too (:func:`start_poses`).
"""

from __future__ import annotations

import math

import numpy as np

from buzzwire.env import BuzzWireEnv

ATTEMPTS = 10
"""Poses drawn before an exploring start gives up and the episode starts at the origin."""

FINISH_WINDOW = 10.0
"""Finish starts (``buzzwire eval --wire finish:N``, ``run.selection_finish_episodes``) begin at a
wire point at most this far (arc length) before the goal, ..."""
FINISH_LATERAL = 0.5
"""... shifted sideways by U(-FINISH_LATERAL, FINISH_LATERAL) ..."""
FINISH_HEADING = math.radians(5.0)
"""... and turned from the wire's local heading by U(-FINISH_HEADING, FINISH_HEADING) rad: a near-aligned approach."""


def first_start_index(wire: np.ndarray, goal_index: int, window: float | None) -> int:
    """The first index an exploring start may draw: 0, or with ``window`` the first wire point
    at most ``window`` (arc length) before the goal point."""
    if window is None:
        return 0
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(wire[: goal_index + 1], axis=0), axis=1))])
    return int(np.searchsorted(arc, arc[-1] - window * (1.0 + 1e-9)))  # the tolerance absorbs rounding of the sums


def draw_pose(
    wire: np.ndarray,
    goal_index: int,
    rng: np.random.Generator,
    *,
    lateral: float,
    heading: float,
    window: float | None = None,
) -> tuple[float, float, float]:
    """A pose at a wire point of index in [first, goal_index) (:func:`first_start_index`),
    shifted along the wire's left normal by U(-lateral, lateral) and turned from the local
    heading by U(-heading, heading) rad."""
    first = min(first_start_index(wire, goal_index, window), max(goal_index - 1, 0))
    j = int(rng.integers(first, max(goal_index, first + 1)))
    step = wire[j + 1] - wire[j]  # j < goal_index <= len(wire) - 1
    tangent = math.atan2(step[1], step[0])
    shift = rng.uniform(-lateral, lateral)
    x = float(wire[j, 0]) - math.sin(tangent) * shift
    y = float(wire[j, 1]) + math.cos(tangent) * shift
    return x, y, tangent + rng.uniform(-heading, heading)


def free_pose(
    env: BuzzWireEnv, rng: np.random.Generator, *, lateral: float, heading: float, window: float | None = None
) -> tuple[float, float, float] | None:
    """A pose drawn by :func:`draw_pose` on the env's current wire that does not hit, or None
    if ``ATTEMPTS`` drawn poses all hit. Reads the env only."""
    for _ in range(ATTEMPTS):
        pose = draw_pose(env.wire, env.goal_index, rng, lateral=lateral, heading=heading, window=window)
        if not env.hits_at(pose):
            return pose
    return None


def exploring_reset(
    env: BuzzWireEnv, rng: np.random.Generator, *, lateral: float, heading: float, window: float | None = None
) -> tuple[np.ndarray, dict] | None:
    """Restart the env's current episode (same wire) at a :func:`free_pose`; None (and the env
    untouched) if there is none."""
    pose = free_pose(env, rng, lateral=lateral, heading=heading, window=window)
    return None if pose is None else env.reset(options={"wire": env.wire, "pose": pose})


def start_poses(
    env: BuzzWireEnv,
    wires: list[np.ndarray],
    rng: np.random.Generator,
    *,
    lateral: float,
    heading: float,
    window: float | None = None,
) -> list[tuple[float, float, float] | None]:
    """One :func:`free_pose` per wire (None: start at the origin), for evaluation episodes that
    start along the wire (finish starts: the ``FINISH_*`` spreads). Resets ``env`` to each wire."""
    poses = []
    for wire in wires:
        env.reset(options={"wire": wire})
        poses.append(free_pose(env, rng, lateral=lateral, heading=heading, window=window))
    return poses
