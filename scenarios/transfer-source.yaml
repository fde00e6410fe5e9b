# Transfer experiment, source (benchmarks/transfer.py, docs/embedded.md "Transfer"):
# leader + 1 follower, full 9x9/7x7 profile; its weights are projected onto 5x5/3x3.
# 70-deg cones: estimator v2 is exact where two cones see the leader (docs/sensors.md).
name: transfer-source
description: Leader + 1 follower, full profile, IR state; source of the 5x5/3x3 transfer.
followers:
  count: 1
sensors:
  aperture_deg: 70.0
state:
  source: sensors
learner:
  profile: full
run:
  steps: 150000
  seed: 0
  window: 20000
  stabilisation_window: 10000
  log_interval: 1000
  record_interval: 0
  checkpoint_interval: 0
