# @package _global_
# Supplement A.3, Figure 2(b): pure exploration on Ant Maze, ours vs RND, 10k steps, 3 seeds.
#   hx-run -m paper=rnd_psne_antmaze      (6 runs)
defaults:
  - override /experiment: explore   # the loop it sweeps (conf/experiment/)
  - _self_

experiment:
  sweep: rnd_psne_antmaze

hydra:
  sweeper:
    params:
      env: antmaze
      method: ours,rnd
      seed: 0,1,2
