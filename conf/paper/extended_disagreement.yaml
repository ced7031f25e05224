# @package _global_
# The supplement's extended Disagreement comparison [supp A.2]: ours, Disagreement as an RL reward
# (sac_imagination) and Disagreement optimized by differentiation (disagreement_diff), on Acrobot,
# Ant Maze and the Hand block, 3 seeds.
#   hx-run -m paper=extended_disagreement      (27 runs under one MLflow parent run)
defaults:
  - override /experiment: explore   # the loop it sweeps (conf/experiment/)
  - _self_

experiment:
  sweep: extended_disagreement

hydra:
  sweeper:
    params:
      env: acrobot,antmaze,hand_block
      method: ours,disagreement,disagreement_diff
      seed: 0,1,2
