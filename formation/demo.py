"""`formation demo` until the learning run exists: a short world simulation with a printed summary.

The leader follows the default circle with its floor sensors (`formation.physics.leader`). The followers
are driven by a HAND-WRITTEN PROPORTIONAL FOLLOW CONTROLLER, not by learning: each one reads the
ground-truth distance and bearing to the robot in front and sets its forward speed proportional to
the distance error and its turn rate proportional to the bearing.
"""

from __future__ import annotations

import math

import numpy as np

from formation.physics.epuck import AXLE_M, BODY_RADIUS_M, MAX_WHEEL_SPEED_M_S
from formation.physics.kinematics import twist_to_wheels, wrap_angle
from formation.physics.leader import Leader
from formation.physics.track import Circle
from formation.physics.world import World, line_up
from formation.sensors.floor import floor_readings

FOLLOW_DISTANCE_M = 0.13
"""Centre-to-centre distance the hand-written follow controller aims for."""
DISTANCE_GAIN_PER_S = 3.0
"""Forward speed per metre of distance error (1/s)."""
BEARING_GAIN_PER_S = 2.0
"""Turn rate per radian of bearing (1/s)."""


def distance_and_bearing(follower: np.ndarray, front: np.ndarray) -> tuple[float, float]:
    """Ground-truth centre distance and bearing (+ = left) of the front robot seen from the follower."""
    dx = float(front[0] - follower[0])
    dy = float(front[1] - follower[1])
    return math.hypot(dx, dy), float(wrap_angle(math.atan2(dy, dx) - float(follower[2])))


def proportional_follow(
    follower: np.ndarray, front: np.ndarray, target_distance: float = FOLLOW_DISTANCE_M
) -> tuple[float, float]:
    """HAND-WRITTEN proportional follow controller: wheel speeds (left, right), clipped.

    v = k_d (distance - target) cos(bearing) (no reversing), omega = k_b bearing.
    """
    distance, bearing = distance_and_bearing(follower, front)
    v = max(0.0, DISTANCE_GAIN_PER_S * (distance - target_distance) * math.cos(bearing))
    v = min(v, MAX_WHEEL_SPEED_M_S)
    v_left, v_right = twist_to_wheels(v, BEARING_GAIN_PER_S * bearing, AXLE_M)
    limit = MAX_WHEEL_SPEED_M_S
    return min(max(float(v_left), -limit), limit), min(max(float(v_right), -limit), limit)


def run_world_demo(n_followers: int = 4, steps: int = 2000, seed: int = 0) -> dict:
    """Run the leader on the default circle with n_followers hand-controlled followers; return a summary."""
    rng = np.random.default_rng(seed)
    track = Circle()
    n = n_followers + 1
    world = World(n, poses=line_up(track, n, spacing=FOLLOW_DISTANCE_M))
    leader = Leader()
    leader.reset(rng)
    speeds = np.zeros((n, 2))
    offsets = np.empty(steps)
    distances = np.empty((steps, n_followers))
    bearings = np.empty((steps, n_followers))
    progress = 0.0
    s_prev = float(track.project(world.poses()[:1, :2])[0][0])
    robot_contacts = wall_contacts = 0
    poses = world.poses()
    for k in range(steps):
        speeds[0] = leader.command(floor_readings(track, poses[:1])[0], rng)
        for i in range(1, n):
            speeds[i] = proportional_follow(poses[i], poses[i - 1])
        world.set_wheel_speeds(speeds)
        contacts = world.step()
        robot_contacts += len(contacts.pairs)
        wall_contacts += int(contacts.wall.sum())
        poses = world.poses()
        s, lateral = track.project(poses[:1, :2])
        offsets[k] = abs(lateral[0])
        progress += float(track.arc_delta(s_prev, s[0]))
        s_prev = float(s[0])
        for i in range(1, n):
            distances[k, i - 1], bearings[k, i - 1] = distance_and_bearing(poses[i], poses[i - 1])
    return {
        "controller": "hand-written proportional follow controller (ground-truth poses), not learned",
        "steps": steps,
        "simulated_s": world.time_s,
        "laps": progress / track.length,
        "leader_mean_offset_m": float(offsets.mean()) if steps else 0.0,
        "leader_max_offset_m": float(offsets.max()) if steps else 0.0,
        "target_distance_m": FOLLOW_DISTANCE_M,
        "followers": [
            {
                "name": f"follower_{i}",
                "mean_distance_m": float(distances[:, i - 1].mean()) if steps else math.nan,
                "mean_distance_error_m": float(distances[:, i - 1].mean() - FOLLOW_DISTANCE_M) if steps else math.nan,
                "mean_abs_bearing_rad": float(np.abs(bearings[:, i - 1]).mean()) if steps else math.nan,
            }
            for i in range(1, n)
        ],
        "robot_contacts": robot_contacts,
        "wall_contacts": wall_contacts,
        "min_distance_m": float(distances.min()) if steps and n_followers else math.nan,
        "body_diameter_m": 2 * BODY_RADIUS_M,
    }


def print_world_demo(summary: dict) -> None:
    """Print the summary of `run_world_demo` as a few readable lines."""
    n_followers = len(summary["followers"])
    print(f"World demo: leader + {n_followers} followers, {summary['steps']} steps ({summary['simulated_s']:.1f} s)")
    print(f"Followers: {summary['controller']}")
    mean_mm = summary["leader_mean_offset_m"] * 1000
    max_mm = summary["leader_max_offset_m"] * 1000
    print(f"Leader: {summary['laps']:.2f} laps of the circle, offset from the line mean {mean_mm:.2f} mm, max {max_mm:.2f} mm")
    target_cm = summary["target_distance_m"] * 100
    for follower in summary["followers"]:
        distance_cm = follower["mean_distance_m"] * 100
        error_cm = follower["mean_distance_error_m"] * 100
        bearing_deg = math.degrees(follower["mean_abs_bearing_rad"])
        print(f"  {follower['name']}: mean distance {distance_cm:.1f} cm (target {target_cm:.1f} cm, "
              f"error {error_cm:+.1f} cm), mean |bearing| {bearing_deg:.1f} deg")  # fmt: skip
    robot, wall = summary["robot_contacts"], summary["wall_contacts"]
    print(f"Contacts: robot-robot {robot} (pair x period), robot-wall {wall} (robot x period)")
