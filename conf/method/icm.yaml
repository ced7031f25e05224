# @package _global_
# ICM (Pathak et al. 2017) as in the supplement's comparisons: the forward model's prediction error
# on the observed transition, from a static ensemble's mean. Policy: the env's default.
defaults:
  - override /model: ensemble
  - override /reward: icm
  - override /sac: exp
method:
  name: icm
