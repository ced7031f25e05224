# @package _global_
# PSNE (Plappert et al. 2017; supplement A.3): SAC on the task reward, exploring with parameter-space
# noise on its actor. No model, no intrinsic reward, no exploration stage; experiment=transfer.
defaults:
  - override /model: none
  - override /reward: none
  - override /policy: none
  - override /task_agent: psne
  - override /sac: sac_v1
  - override /experiment: transfer
method:
  name: psne
