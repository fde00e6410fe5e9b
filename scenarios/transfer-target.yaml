# Transfer experiment, target (benchmarks/transfer.py, docs/embedded.md "Transfer"):
# the same world as transfer-source.yaml with the reduced 5x5/3x3 profile, learned from
# scratch or started with `formation run-from ... --init-weights` (projected source weights).
name: transfer-target
description: Leader + 1 follower, embedded 5x5/3x3 profile; from scratch or from transferred weights.
followers:
  count: 1
sensors:
  aperture_deg: 70.0
state:
  source: sensors
learner:
  profile: embedded
  # a smaller step size than the default 0.1 for both arms: with 0.1 the transferred policy is
  # good at once but later degrades for a while (docs/embedded.md, "Transfer"); from scratch
  # 0.02 stabilises about as fast as 0.1.
  alpha: 0.02
run:
  steps: 100000
  seed: 0
  window: 20000
  stabilisation_window: 10000
  log_interval: 1000
  record_interval: 0
  checkpoint_interval: 0
