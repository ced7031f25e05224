# @package _global_
# Ratzlaff et al.: the generator (amortized SVGD) with the ensemble-variance reward.
# Policy: the env's default (mcts on the chain, sac_imagination on continuous envs).
defaults:
  - override /model: generator
  - override /reward: variance
  - override /sac: exp       # Table 1: lr 1e-3, batch 4096, alpha 0.02, reward scale 1
method:
  name: ours
