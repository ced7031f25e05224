# @package _global_
# MAX (Shyam et al. 2019). Discrete envs: static ensemble + JSD (supplement, chain);
# continuous envs: probabilistic ensemble + Jensen-Renyi divergence.
defaults:
  - override /model: max_${family}
  - override /reward: max_${family}
method:
  name: max
