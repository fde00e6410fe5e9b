# The real robots' reduced profile (poster: the Overo COM could not keep up with 9x9/7x7):
# 5x5 log state x 3x3 uniform action, otherwise as paper-line4.
name: embedded-line4
description: Leader + 4 followers, embedded 5x5/3x3 profile, state from the proximity sensors.
followers:
  count: 4
  distance_band: [0.09, 0.17]
state:
  source: sensors
learner:
  profile: embedded
run:
  steps: 1300000
  seed: 0
  window: 100000
  log_interval: 1000
  record_interval: 1000
  checkpoint_interval: 100000
