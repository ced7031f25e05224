# @package _global_
# Acrobot with a continuous torque in [-1, 1] (gymnasium's Acrobot-v1 dynamics): docs/methods.md section 4.
defaults:
  - override /family: continuous
  - override /policy: sac_imagination

env:
  name: acrobot
  id: hx/Acrobot-v0
  entry_point: hx.envs.acrobot:ContinuousAcrobotEnv   # the env's class: hx/envs registers id -> entry_point (and max_episode_steps)
  requires: []
  # Coverage of a 20x20 grid over (theta1, theta2), and the highest tip height reached.
  metric:
    _target_: hx.envs.acrobot.AcrobotCoverage
  # Every other key is passed to gymnasium.make(id, ...). Task reward: Acrobot-v1's -1 per step
  # below the goal height, 0 above it; never terminates.
  max_episode_steps: 500
