# @package _global_
# scale=small on continuous envs: 10k real steps as in the paper, with models and SAC sized for a
# 2-core CPU (a 10k-step Ant Maze run in well under 45 minutes). Models continue training between
# refits instead of refitting from scratch for 50 epochs (which is quadratic in the run's length).
model:
  ensemble_size: 8
  hidden_sizes: [128, 128]
  fit:
    every: 50
    epochs: null
    steps: 50
    batch_size: 256
    from_scratch: false
sac:
  batch_size: 256
scale:
  # disagreement_diff's actor at the same share of its paper budget as the SAC-trained methods get of
  # theirs: those train 40 + 4 x 20 = 120 updates per retraining here against 100 + (50 - 3) x 50 = 2450
  # at scale=paper (a fresh agent's first 3 imagined episodes act at random), at half the retrainings
  # (refits every 50 steps, not 25): 2.45 %. The actor's paper budget is 100 steps per refit, so 5 here
  # (2.5 %). scale.diff.updates=100 gives its earlier, half-of-paper budget (docs/fidelity.md).
  diff:
    updates: 5
    batch_size: 256
  transfer:               # experiment=transfer on a CPU: the paper's exploration, 100k steps in all
    warmup_steps: 5000
    total_steps: 100000
    eval_every: 5000
    eval_episodes: 3
