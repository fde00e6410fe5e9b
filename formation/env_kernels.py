"""The env's per-step bookkeeping as compiled loops (`formation.jit`): state, flags, counters, reward.

`FormationEnv._sense` and `step_arrays` call these once per step for all followers instead of
a dozen small numpy operations each. Every line is the scalar form of the numpy code it
replaced; tests/test_env_kernels.py checks them against that numpy form and the interpreted
kernels against the compiled ones.
"""

from __future__ import annotations

import numpy as np

from formation.jit import kernel
from formation.rewards import reward_of


@kernel
def grid_index(inner0, inner1, n1, x0, x1):
    """Index of (x0, x1) on a grid of edge-defined tilings (`bisect_right` on the inner edges,
    as `Tiling.index`), or -1 when an input is NaN."""
    if x0 != x0 or x1 != x1:
        return -1
    return np.searchsorted(inner0, x0, side="right") * n1 + np.searchsorted(inner1, x1, side="right")


@kernel
def follower_states_into(truth, estimates, last_angle, optimal_distance, reach, field_of_view,
                         band_lo, band_hi, distance_range, absolute, inner0, inner1, n1,
                         state, state_index, true_index, lost, sensed, in_band):
    """Per follower f, from the ground-truth errors `truth` (F, 2) and the estimator's
    `estimates` (F, 3: distance error, angular error, IR lost):

    * `lost[f]`: ground truth, the predecessor is out of reach of every front cone (centre
      distance > `reach` or bearing beyond ±`field_of_view`); `sensed[f]`: the IR sees it;
    * `in_band[f]`: centre distance within [band_lo, band_hi];
    * `state[f]`: the ground truth when `absolute`, else the estimate, or
      (distance_range, last sensed angle) while the IR sees nothing (`last_angle` is updated);
    * `true_index[f]`, `state_index[f]`: their grid indices.

    Returns False when a grid input is NaN (nothing is valid then).
    """
    for f in range(truth.shape[0]):
        true_d, true_a = truth[f, 0], truth[f, 1]
        distance = true_d + optimal_distance
        lost[f] = distance > reach or abs(true_a) > field_of_view
        in_band[f] = band_lo <= distance <= band_hi
        sensed[f] = estimates[f, 2] == 0.0
        true_index[f] = grid_index(inner0, inner1, n1, true_d, true_a)
        if absolute:
            state[f, 0], state[f, 1] = true_d, true_a
            state_index[f] = true_index[f]
        else:
            if sensed[f]:
                last_angle[f] = estimates[f, 1]
                state[f, 0], state[f, 1] = estimates[f, 0], estimates[f, 1]
            else:
                state[f, 0], state[f, 1] = distance_range, last_angle[f]
            state_index[f] = grid_index(inner0, inner1, n1, state[f, 0], state[f, 1])
        if true_index[f] < 0 or state_index[f] < 0:
            return False
    return True


@kernel
def step_outcome_into(lost, unseen, lost_after_steps, collided, truth, true_index, optimal_state,
                      w_cell, w_distance, w_angle, w_lost, w_collision, distance_range, angle_range,
                      declared_lost, episode_end, reward):
    """Lost counters, episode ends and rewards of one step; returns whether any episode ended.

    `unseen[f]` counts the steps the predecessor has been out of reach (`lost`); a follower is
    declared lost when it reaches `lost_after_steps`; its learning episode ends when declared
    lost or `collided`; the reward is `rewards.follower_reward` from the ground truth.
    """
    any_end = False
    for f in range(lost.shape[0]):
        unseen[f] = unseen[f] + 1 if lost[f] else 0
        declared_lost[f] = unseen[f] >= lost_after_steps
        episode_end[f] = declared_lost[f] or collided[f]
        any_end = any_end or episode_end[f]
        reward[f] = reward_of(truth[f, 0], truth[f, 1], true_index[f] == optimal_state, declared_lost[f],
                              collided[f], w_cell, w_distance, w_angle, w_lost, w_collision,
                              distance_range, angle_range)
    return any_end
