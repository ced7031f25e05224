# @package _global_
# gymnasium HalfCheetah-v5 (float32 observations), standard forward reward: docs/methods.md section 4.
defaults:
  - override /family: continuous
  - override /policy: sac_imagination
  - override /experiment: transfer   # Table 2; experiment=explore for pure exploration

env:
  name: halfcheetah
  id: hx/HalfCheetah-v0
  entry_point: hx.envs.halfcheetah:HalfCheetahFloat32Env   # the env's class: hx/envs registers id -> entry_point (and max_episode_steps)
  requires: [mujoco]
  # Coverage of a 20x20 grid over (pitch obs[1], forward velocity obs[8] in [-5, 15] m/s).
  metric:
    _target_: hx.envs.halfcheetah.HalfCheetahCoverage
  # Every other key is passed to gymnasium.make(id, ...) (HalfCheetah-v5's own arguments work).
  max_episode_steps: 1000
