# The demo default (`make demo`): a leader and 2 followers, full profile, short run.
# Learns visibly in about a minute on a 2-core machine.
name: quick
description: Leader + 2 followers on the 0.5 m circle, state from the IR sensors, full 9x9/7x7 profile.
followers:
  count: 2
state:
  source: sensors
learner:
  profile: full
run:
  steps: 150000
  seed: 0
  window: 20000
  log_interval: 1000
  record_interval: 500
  checkpoint_interval: 50000
