# @package _global_
# Table 2 [supp]: {ours, SAC} x {warm-up, none} x the task agent's SAC set {sac_v1, exp}, 3 seeds,
# HalfCheetah return after transfer.total_steps (1M in the paper).
#   hx-run -m paper=table2           (24 runs under one MLflow parent run)
defaults:
  - override /experiment: transfer   # the loop it sweeps (conf/experiment/)
  - _self_

experiment:
  sweep: table2

hydra:
  sweeper:
    params:
      env: halfcheetah
      method: ours,sac
      transfer.warmup: true,false
      sac@transfer.agent: sac_v1,exp
      seed: 0,1,2
