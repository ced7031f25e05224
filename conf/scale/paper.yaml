# @package _global_
# The supplement's sizes (the default). Model sizes come from the model and env configs.
scale:
  name: paper
  mcts_iterations: 25
  mcts_rollouts: 10
