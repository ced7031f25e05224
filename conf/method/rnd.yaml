# @package _global_
# RND (Burda et al. 2018; supplement A.3): no dynamics model; SB3 SAC in the real env rewarded by the
# random-network-distillation bonus. Continuous envs only.
defaults:
  - override /model: none
  - override /reward: rnd
  - override /policy: sac_reward
  - override /sac: exp
policy:
  agent:
    normalize_states: false  # no dynamics model, so no model normalizer: the agent reads raw states
method:
  name: rnd
