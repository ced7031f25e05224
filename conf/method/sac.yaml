# @package _global_
# The SAC baseline of Tables 1 and 2 (Haarnoja et al. 2018): no exploration stage, no model; in
# experiment=transfer the task agent (transfer.agent, SAC v1's set by default) trains from scratch,
# with transfer.warmup_steps uniformly random steps first when transfer.warmup=true.
defaults:
  - override /model: none
  - override /reward: none
  - override /policy: none
  - override /task_agent: sac
  - override /sac: sac_v1       # Table 1's SAC column
  - override /experiment: transfer
method:
  name: sac
