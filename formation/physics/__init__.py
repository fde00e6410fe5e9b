"""The simulated world: e-puck constants, kinematics, tracks, the line-following leader, the Pymunk world."""
