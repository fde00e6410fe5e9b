"""Action table (thesis Table C.4, written out row by row) and the transition of eq. 4.2."""

import math

import numpy as np
import pytest

from buzzwire.actions import N_ACTIONS, action_signs, action_table, transition, wrap_angle

H = 1.0 / math.sqrt(2.0)
# Table C.4: (du / u_step, dw / w_step, dtheta / theta_step), transcribed from the thesis.
# Row 24 is garbled in the seed text; it is (+u/sqrt2, +w/sqrt2, -theta) (SPEC section 10).
TABLE_C4 = [
    (-H, -H, -1), (-H, -H, 0), (-H, -H, 1),
    (0, -1, -1), (0, -1, 0), (0, -1, 1),
    (H, -H, -1), (H, -H, 0), (H, -H, 1),
    (-1, 0, -1), (-1, 0, 0), (-1, 0, 1),
    (0, 0, -1), (0, 0, 0), (0, 0, 1),
    (1, 0, -1), (1, 0, 0), (1, 0, 1),
    (-H, H, -1), (-H, H, 0), (-H, H, 1),
    (0, 1, -1), (0, 1, 0), (0, 1, 1),
    (H, H, -1), (H, H, 0), (H, H, 1),
]


@pytest.mark.parametrize("row", range(N_ACTIONS))
def test_action_table_matches_table_c4_row_by_row(row):
    x_step, y_step, theta_step = 2.0, 3.0, math.pi / 18
    du, dw, dth = TABLE_C4[row]
    expected = (du * x_step, dw * y_step, dth * theta_step)
    assert action_table(x_step, y_step, theta_step)[row] == pytest.approx(expected, abs=1e-15)


def test_every_translation_has_the_same_length_with_equal_steps():
    table = action_table(1.0, 1.0, 0.1)
    lengths = np.hypot(table[:, 0], table[:, 1])
    moving = lengths > 0
    assert moving.sum() == 24  # 27 minus the three pure rotations 12, 13, 14
    assert lengths[moving] == pytest.approx(np.ones(24))


def test_action_signs_rejects_out_of_range():
    assert action_signs(13) == (0, 0, 0)
    with pytest.raises(ValueError):
        action_signs(27)
    with pytest.raises(ValueError):
        action_signs(-1)


def test_local_transition_hand_cases():
    # heading 90 deg: forward u is +y, lateral w (left) is -x
    x, y, th = transition((1.0, 2.0, math.pi / 2), (1.0, 0.0, 0.0), "local")
    assert (x, y, th) == pytest.approx((1.0, 3.0, math.pi / 2))
    x, y, th = transition((1.0, 2.0, math.pi / 2), (0.0, 1.0, 0.0), "local")
    assert (x, y) == pytest.approx((0.0, 2.0))
    # heading 30 deg, du = 2, dw = 1, rotation applied after the translation (uses the old heading)
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    x, y, th = transition((0.0, 0.0, math.pi / 6), (2.0, 1.0, 0.25), "local")
    assert (x, y, th) == pytest.approx((2 * c - 1 * s, 2 * s + 1 * c, math.pi / 6 + 0.25))


def test_global_transition_ignores_heading():
    assert transition((1.0, 2.0, 2.0), (0.5, -1.0, 0.1), "global") == pytest.approx((1.5, 1.0, 2.1))


def test_action_16_differs_between_frames_as_in_figure_c1():
    move = tuple(action_table(1.0, 1.0, math.pi / 36)[16])  # +u only
    pose = (0.0, 0.0, math.pi / 4)
    assert transition(pose, move, "global")[:2] == pytest.approx((1.0, 0.0))
    assert transition(pose, move, "local")[:2] == pytest.approx((H, H))


def test_heading_is_wrapped():
    assert transition((0.0, 0.0, math.pi - 0.01), (0.0, 0.0, 0.02), "local")[2] == pytest.approx(-math.pi + 0.01)
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == pytest.approx(math.pi)
    with pytest.raises(ValueError):
        transition((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), "polar")
