# @package _global_
# Supplement A.3, Figure 2(a): HalfCheetah with external reward for ours, RND, PSNE and SAC, 3 seeds.
# ours explores first (10k steps) and transfers; rnd_bonus (SAC on the task reward plus RND's bonus),
# psne and sac train the task agent alone. The
# pure-exploration half (Figure 2(b), Ant Maze) is paper=rnd_psne_antmaze; launchers/rnd_psne.sh
# runs both.   hx-run -m paper=rnd_psne      (12 runs)
defaults:
  - override /experiment: transfer   # the loop it sweeps (conf/experiment/)
  - _self_

experiment:
  sweep: rnd_psne

hydra:
  sweeper:
    params:
      env: halfcheetah
      method: ours,rnd_bonus,psne,sac
      seed: 0,1,2
