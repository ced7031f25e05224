# @package _global_
# Disagreement (Pathak et al. 2019) as an intrinsic reward: a static ensemble with the variance reward.
defaults:
  - override /model: ensemble
  - override /reward: variance
  - override /sac: exp       # Table 1: lr 1e-3, batch 4096, alpha 0.02, reward scale 1
method:
  name: disagreement
