# @package _global_
# Table 1 [supp]: every method with its Table 1 SAC settings (conf/method/*.yaml pick conf/sac/*),
# transferred to HalfCheetah with and without warm-up, 3 seeds.
#   hx-run -m paper=table1           (30 runs under one MLflow parent run)
defaults:
  - override /experiment: transfer   # the loop it sweeps (conf/experiment/)
  - _self_

experiment:
  sweep: table1

hydra:
  sweeper:
    params:
      env: halfcheetah
      method: ours,max,disagreement,icm,sac
      transfer.warmup: true,false
      seed: 0,1,2
