import math

import numpy as np
import pytest

from formation.physics.track import Circle
from formation.sensors.floor import floor_readings, floor_sensor_points, line_profile


def test_sensor_points_by_hand():
    # robot at (1, 2) heading +y: forward is +y, left is -x
    points = floor_sensor_points(np.array([[1.0, 2.0, math.pi / 2]]))
    assert np.allclose(points[0], [[0.99, 2.03], [1.0, 2.03], [1.01, 2.03]])
    # other offsets, heading -x: forward is -x, left is -y
    other = floor_sensor_points(np.array([[0.0, 0.0, math.pi], [0.0, 0.0, 0.0]]), 0.05, (0.02, 0.0, -0.02))
    assert np.allclose(other[0], [[-0.05, -0.02], [-0.05, 0.0], [-0.05, 0.02]])
    assert np.allclose(other[1], [[0.05, 0.02], [0.05, 0.0], [0.05, -0.02]])


def test_profile_equals_box_convolved_with_logistic_spot():
    """Independent reference: numerically integrate the logistic spot density over the dark stripe."""
    width, scale = 0.02, 0.002
    u = np.linspace(-width / 2, width / 2, 20001)  # positions across the stripe
    for d in (0.0, 0.004, 0.01, -0.013, 0.03):
        z = (u - d) / scale
        density = np.exp(-z) / (scale * (1 + np.exp(-z)) ** 2)
        reference = np.trapezoid(density, u)
        assert line_profile(np.array(d), width, scale) == pytest.approx(reference, abs=1e-7)


def test_profile_is_symmetric_bounded_and_decreasing():
    d = np.linspace(0, 0.05, 500)
    values = line_profile(d)
    assert np.allclose(values, line_profile(-d))
    assert np.all((values >= 0) & (values <= 1))
    assert np.all(np.diff(values) < 0)
    assert values[0] == pytest.approx(math.tanh(0.02 / (4 * 0.002))) and values[-1] < 1e-6  # d = 0 by hand


def test_readings_on_and_beside_the_circle():
    circle = Circle()
    # on the line at s = 0 (point (0.5, 0)), heading along the line (+y)
    on = floor_readings(circle, np.array([[0.5, 0.0, math.pi / 2]]))[0]
    # by hand: sensors at (0.5 -+ 0.01, 0.03); their distance from the line is |0.5 - radius of the point|
    expected = line_profile(np.array([0.5 - math.hypot(x, 0.03) for x in (0.49, 0.5, 0.51)]))
    assert np.allclose(on, expected)
    assert on[1] > on[0] > on[2]  # the line curves left: the left sensor sees more of it
    # robot 6 mm right of the line (outside the CCW circle): the line is to its left
    shifted = floor_readings(circle, np.array([[0.506, 0.0, math.pi / 2]]))[0]
    assert shifted[0] > on[0] and shifted[2] < on[2]
    # far away: nothing
    assert np.all(floor_readings(circle, np.array([[0.0, 0.0, 0.0]])) < 1e-6)
    # vectorised over robots
    both = floor_readings(circle, np.array([[0.5, 0.0, math.pi / 2], [0.506, 0.0, math.pi / 2]]))
    assert np.allclose(both, [on, shifted])
