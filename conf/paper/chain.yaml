# @package _global_
# The supplement's chain comparison as a sweep: ours, MAX, Disagreement and random, 5 seeds.
#   hx-run -m paper=chain            (20 runs under one MLflow parent run)
defaults:
  - override /experiment: explore   # the loop it sweeps (conf/experiment/)
  - _self_

experiment:
  sweep: chain

hydra:
  sweeper:
    params:
      env: chain
      method: ours,max,disagreement,random
      seed: 0,1,2,3,4
