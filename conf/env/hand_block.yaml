# @package _global_
# Shadow hand with a block (gymnasium-robotics HandManipulateBlock-v1), no goal, no reward: docs/methods.md section 4.
defaults:
  - override /family: continuous
  - override /policy: sac_imagination

env:
  name: hand_block
  id: hx/HandBlock-v0
  entry_point: hx.envs.hand_block:HandBlockExploreEnv   # the env's class: hx/envs registers id -> entry_point (and max_episode_steps)
  requires: [gymnasium_robotics]
  # Block orientation as xyz Euler angles, 8 bins of 45 degrees each: bins visited of 8^3 = 512.
  metric:
    _target_: hx.envs.hand_block.HandBlockCoverage
  # Every other key is passed to gymnasium.make(id, ...).
  max_episode_steps: 300
