"""A scripted policy that knows the true geometry finishes the wires without a single hit.

This proves the game is solvable as modelled: sine and corner wires of the training sets, the
policy-A/B amplitude of 20, and the four-left-corners wire (its corners are passable by a loop
of diameter 10). The policy's own collision check is the brute-force one of geometry.hits on
the points within reach, not the env's grid.
"""

import math

import numpy as np
import pytest

from buzzwire.actions import action_table, transition, wrap_angle
from buzzwire.env import BuzzWireEnv
from buzzwire.geometry import hits, progress_index
from buzzwire.wires import corner_shape, four_left_corners, rotate, sine_shape

LOOK_AHEAD, CHORD, HEADING_WEIGHT = 3.0, 4.0, 4.0


def along(arc, j, ds):
    """Index of the wire point ``ds`` of arc length after point j (clamped to the wire)."""
    return int(np.clip(np.searchsorted(arc, arc[j] + ds), 0, len(arc) - 1))


def scripted_episode(env, wire, max_steps=400, excluded=()):
    """Greedy one-step look-ahead: among the non-hitting actions (minus ``excluded``), move towards
    a point a little ahead on the wire and turn towards the local chord direction.
    Returns (finished, steps, hits)."""
    env.reset(options={"wire": wire})
    cfg = env.config
    obstacles = np.concatenate((env.wire, env.walls))
    arc = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(wire, axis=0), axis=1))))
    moves = [tuple(m) for m in action_table(cfg.x_step, cfg.y_step, cfg.theta_step)]
    # a point can only be hit after one move if it is within corner reach + r_wire + one step
    reach = cfg.corner_reach + cfg.thickness + math.hypot(cfg.x_step, cfg.y_step)
    n_hits = 0
    for step in range(1, max_steps + 1):
        pose = env.pose
        j = progress_index(pose[:2], wire)
        beyond = arc[j] + LOOK_AHEAD - arc[-1]
        if beyond > 0:  # past the end: aim along the last segment
            tangent = (wire[-1] - wire[-2]) / np.linalg.norm(wire[-1] - wire[-2])
            target = wire[-1] + beyond * tangent
        else:
            target = wire[along(arc, j, LOOK_AHEAD)]
        back, ahead = wire[along(arc, j, -CHORD)], wire[along(arc, j, CHORD)]
        heading = math.atan2(ahead[1] - back[1], ahead[0] - back[0])
        near = obstacles[np.hypot(obstacles[:, 0] - pose[0], obstacles[:, 1] - pose[1]) <= reach]
        best, best_score = 13, -math.inf
        for action, move in enumerate(moves):
            if action in excluded:
                continue
            new = transition(pose, move, cfg.frame)
            if hits(new, near, diameter=cfg.diameter, length=cfg.length, thickness=cfg.thickness):
                continue
            score = -math.hypot(new[0] - target[0], new[1] - target[1])
            score -= HEADING_WEIGHT * abs(wrap_angle(new[2] - heading))
            if score > best_score:
                best, best_score = action, score
        _, _, terminated, _, info = env.step(best)
        n_hits += info["hit"]
        if terminated:
            return True, step, n_hits
    return False, max_steps, n_hits


CASES = {
    "straight": np.column_stack((np.linspace(0, 100, 1000), np.zeros(1000))),
    "sine_a10_one_wave": sine_shape(100.0, 1000, 10.0, 1 / 100),
    "sine_a20_two_waves_rotated": rotate(sine_shape(100.0, 1000, -20.0, 2 / 100), 0.6),
    "corner_left_first": corner_shape(100.0, 1000, 1.0),
    "corner_right_first_rotated": rotate(corner_shape(100.0, 1000, -1.0), -0.7),
    "four_left_corners": four_left_corners(),
}


@pytest.mark.parametrize("name", CASES)
def test_scripted_policy_finishes_without_hits(name):
    env = BuzzWireEnv()  # Table C.3 defaults: d = 10, t = 1, r_wire = 1, steps 1 and pi/36
    finished, steps, n_hits = scripted_episode(env, CASES[name])
    assert finished and n_hits == 0
    assert steps < 400  # inside the registered time limit


def test_scripted_policy_with_the_policy_ab_steps():
    env = BuzzWireEnv(theta_step=math.pi / 18, amp_max=20.0)
    finished, _, n_hits = scripted_episode(env, four_left_corners())
    assert finished and n_hits == 0


@pytest.mark.parametrize("name", CASES)
def test_scripted_policy_needs_no_backward_nor_diagonal_move_nor_the_no_op(name):
    # the 11 actions left by learner.exclude_noop + exclude_backward + exclude_diagonal finish every case
    from buzzwire.train import excluded_actions

    env = BuzzWireEnv(theta_step=math.pi / 18, amp_max=20.0)
    finished, steps, n_hits = scripted_episode(env, CASES[name], excluded=excluded_actions(True, True, True))
    assert finished and n_hits == 0 and steps < 400
