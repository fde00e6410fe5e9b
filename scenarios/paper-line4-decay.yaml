# paper-line4 with exploration decaying linearly from epsilon 0.05 to 0.01 over the 1.3 M steps
# (the poster does not give its epsilon schedule). Everything else as paper-line4.yaml.
name: paper-line4-decay
description: Leader + 4 followers, full profile, IR state, epsilon 0.05 -> 0.01 over the run.
followers:
  count: 4
  distance_band: [0.09, 0.17]
state:
  source: sensors
learner:
  profile: full
  epsilon: 0.05
  epsilon_final: 0.01
  epsilon_decay_steps: 1300000
run:
  steps: 1300000
  seed: 0
  window: 100000
  log_interval: 1000
  record_interval: 1000
  checkpoint_interval: 100000
