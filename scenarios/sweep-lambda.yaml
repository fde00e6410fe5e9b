# Sweep (not a scenario): `formation sweep scenarios/sweep-lambda.yaml`.
# Trace decay lambda x 5 seeds on the poster's scenario, shortened to 40 k steps per trial
# (8 min for all 20 trials on 1 worker at ~2 200 steps/s on a slow 2.0 GHz core; docs/sweep.md has the table).
base: paper-line4.yaml
seeds: [0, 1, 2, 3, 4]
grid:
  learner.lam: [0.0, 0.4, 0.8, 0.95]
set:
  run.steps: 40000
  run.window: 20000
  run.stabilisation_window: 10000
  run.log_interval: 1000
  run.checkpoint_interval: 20000
  run.record_interval: 0
