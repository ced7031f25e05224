# @package _global_
# Seconds, for tests: tiny models and searches, same code path.
scale:
  name: smoke
  mcts_iterations: 4
  mcts_rollouts: 3
model:
  ensemble_size: 3
  hidden_sizes: [32, 32]
experiment:
  episodes: 2
