# paper-line4 with the state computed from absolute coordinates (ground truth; the poster's
# Fig. 2 tiling) instead of the IR estimate. Everything else as paper-line4.yaml.
name: paper-line4-absolute
description: Leader + 4 followers, full profile, state from absolute coordinates, 1.3 M steps.
world:
  track: {kind: circle, radius: 0.5}
  arena_side: 1.6
  dt: 0.05
followers:
  count: 4
  distance_band: [0.09, 0.17]
state:
  source: absolute
learner:
  profile: full
run:
  steps: 1300000
  seed: 0
  window: 100000
  log_interval: 1000
  record_interval: 1000
  checkpoint_interval: 100000
