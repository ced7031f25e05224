# @package _global_
# Ratzlaff et al.: the generator (amortized SVGD) with the ensemble-variance reward.
# Policy: the env's default (mcts on the chain).
defaults:
  - override /model: generator
  - override /reward: variance
method:
  name: ours
