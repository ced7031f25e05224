# @package _global_
# MAX (Shyam et al. 2019). Discrete envs: static ensemble + JSD (supplement, chain);
# continuous envs: probabilistic ensemble + Jensen-Renyi divergence.
defaults:
  - override /model: max_${family}
  - override /reward: max_${family}
  - override /sac: exp       # Table 1: lr 1e-3, batch 4096, alpha 0.02, reward scale 1
method:
  name: max
