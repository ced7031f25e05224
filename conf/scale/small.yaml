# @package _global_
# CPU minutes: smaller models and searches, same code path.
scale:
  name: small
  mcts_iterations: 15
  mcts_rollouts: 8
model:
  ensemble_size: 5
  hidden_sizes: [128, 128]
experiment:
  episodes: 15
