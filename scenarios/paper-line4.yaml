# The poster's simulation: leader + 4 followers in a line on a closed circular loop,
# IR proximity cones (~15 cm), state (distance error, angular error) estimated from the
# 8 proximity readings, 9x9 log state x 7x7 uniform action tiling, epsilon-greedy GQ(lambda),
# about 1.3 M steps (poster Fig. 4).
name: paper-line4
description: Leader + 4 followers, full profile, state from the proximity sensors, 1.3 M steps.
world:
  track: {kind: circle, radius: 0.5}
  arena_side: 1.6
  dt: 0.05
followers:
  count: 4
  distance_band: [0.09, 0.17]
state:
  source: sensors
learner:
  profile: full
run:
  steps: 1300000
  seed: 0
  window: 100000
  log_interval: 1000
  record_interval: 1000
  checkpoint_interval: 100000
