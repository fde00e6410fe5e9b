# Buzz-wire, thesis policy B (no progress reward): App. D env settings, BuzzWire-v3 (local frame, one-hot features).
# Train: buzzwire train scenarios/buzzwire-policy-b.yaml   (see docs/buzzwire-training.md)
env:
  amp_max: 20.0
  eval_episodes: 100          # the fixed validation set; training always draws fresh wires
  percent_sine: 0.75
  reward_finish: 2000.0
  reward_hit: -100.0
  reward_progress: 0.0
  theta_step: 0.17453292519943295   # pi / 18 (10 degrees)
  roi_end: extended           # not App. D: once the wire ends inside the phi disc, phi looks along its last segment (docs/buzzwire.md)
  # obs_ele_h/w 256 and obs_pixel_size 1/8 of App. D only matter for the image variants (v0, v2)
learner:
  tiling: singles_joint_pairs # d_BD, d_AC, phi as linear blocks + the joint and pairwise grids; no theta
  alpha: 0.05                 # shared over the 7 tilings
  alpha_end: 0.005
  alpha_decay_steps: 450000
  eta: 0.0
  lam: 0.5
  gamma: 0.99
  epsilon_start: 1.0
  epsilon_end: 0.05
  epsilon_decay_steps: 20000
  target_epsilon: 0.0         # greedy target: Greedy-GQ(lambda)
  exclude_noop: true          # action 13 (0, 0, 0) is never taken
  exclude_backward: true      # nor the 9 moves with -u
  exclude_diagonal: true      # nor the combined u + w moves: 11 actions left (forward, sideways, turning)
  hit_terminal: true          # the learner treats a hit as terminal (no bootstrap from the pose it stays at); the env goes on
run:
  steps: 500000
  seed: 0
  validation_interval: 25000   # 20 validation points of the raw theta (each: 100 validation + 100 selection episodes); no iterate average
  validation_episodes: 100
  keep_best: true             # keep the weights that did best on 100 separate selection wires ...
  selection_episodes: 100
  selection_finalists: 3      # ... of the 3 best points (ties: the later) on those and 500 more
  selection_final_episodes: 500
  exploring_starts: 0.5         # half the training episodes start on the last 10 units before the goal (a reverse curriculum) ...
  start_window: 10.0            # ... shifted by U(-2, 2) sideways and turned by U(-20, 20) degrees; validation starts at the origin
  recorded_episodes: 3
