"""e-puck constants in one documented place (SI units).

Pinned by docs/architecture.md; the sources are the ones collected in SPEC §2:

* ``BODY_RADIUS_M`` 0.037 m: Enki's e-puck cylinder (``enki/robots/e-puck/EPuck.cpp``);
  the real shell is about 0.035 m (GCtronic e-puck documentation).
* ``WHEEL_RADIUS_M`` 0.0205 m: 41 mm wheel diameter (GCtronic e-puck documentation).
* ``AXLE_M`` 0.053 m: distance between the wheels (GCtronic e-puck documentation).
* ``MAX_WHEEL_SPEED_M_S`` 0.128 m/s: 1000 steps/s = 1 wheel revolution/s (e-puck docs; Enki uses
  12.8 cm/s too).
* ``MASS_KG`` 0.15 kg: Enki's 152 g, rounded.
* ``IR_BEARINGS_RAD``: ps0…ps7 bearings, CCW from forward, from the Webots e-puck PROTO.

Traction (our assumption, not from a source): rubber tyres on a table, Coulomb friction
coefficient ``TYRE_FRICTION`` = 1.0, so the floor can push the robot with at most
``TRACTION_FORCE_N`` = mu * m * g and turn it with at most ``TRACTION_TORQUE_N_M`` =
mu * m * g * axle / 2 (each wheel carries half the weight at half the axle from the centre).
A free e-puck therefore reaches full speed in 0.128 / 9.81 = 13 ms, a quarter of a control period.
"""

from __future__ import annotations

import math

BODY_RADIUS_M = 0.037
WHEEL_RADIUS_M = 0.0205
AXLE_M = 0.053
MAX_WHEEL_SPEED_M_S = 0.128
MASS_KG = 0.15
STEPS_PER_M = 1000 / 0.128
IR_BEARINGS_RAD = tuple(math.radians(deg) for deg in (-17.0, -49.0, -90.0, -153.0, 153.0, 90.0, 49.0, 17.0))

GRAVITY_M_S2 = 9.81
TYRE_FRICTION = 1.0
TRACTION_FORCE_N = TYRE_FRICTION * MASS_KG * GRAVITY_M_S2
TRACTION_TORQUE_N_M = TRACTION_FORCE_N * AXLE_M / 2.0

SHELL_FRICTION = 0.3
"""Friction between two plastic shells or a shell and a wall (assumption)."""
SHELL_ELASTICITY = 0.0
"""Restitution of shell contacts: the e-puck's plastic ring barely bounces (assumption)."""

MOMENT_KG_M2 = 0.5 * MASS_KG * BODY_RADIUS_M**2
"""Moment of inertia of a uniform disc of the body's mass and radius."""

FLOOR_SENSOR_FORWARD_M = 0.03
"""Forward offset of the 3 floor (ground) sensors from the body centre (assumption, see sensors/floor.py)."""
FLOOR_SENSOR_LATERAL_M = (0.01, 0.0, -0.01)
"""Lateral offsets (left, centre, right) of the floor sensors, + = left (assumption, see sensors/floor.py)."""
