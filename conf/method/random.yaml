# @package _global_
# Uniformly random actions: no model, no reward.
defaults:
  - override /model: none
  - override /reward: none
  - override /policy: random
method:
  name: random
