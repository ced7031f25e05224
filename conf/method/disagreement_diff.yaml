# @package _global_
# Disagreement as Pathak et al. (2019) optimize it [supp A.2]: a static ensemble with the variance
# reward, the policy trained by gradient ascent on that variance through the frozen models
# (policy=disagreement_diff) instead of by RL on it. Continuous envs only (the actor is SAC's).
defaults:
  - override /model: ensemble
  - override /reward: variance
  - override /policy: disagreement_diff
  - override /sac: exp       # Table 1: lr 1e-3, hidden [256, 256] (the actor's; batch and alpha unused)
method:
  name: disagreement_diff
