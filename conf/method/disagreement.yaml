# @package _global_
# Disagreement (Pathak et al. 2019) as an intrinsic reward: a static ensemble with the variance reward.
defaults:
  - override /model: ensemble
  - override /reward: variance
method:
  name: disagreement
