# @package _global_
# MAX's ant in a 7-cell U-maze (gymnasium-robotics AntMaze, custom maze_map): REFERENCE.md section 4.
defaults:
  - override /family: continuous
  - override /policy: sac_imagination

env:
  name: antmaze
  id: hx/AntMaze-v0
  requires: [gymnasium_robotics]
  # Number and fraction of the 7 open cells the torso (obs[0:2] = x, y) has been in.
  metric:
    _target_: hx.envs.antmaze.AntMazeCoverage
  # Every other key is passed to gymnasium.make(id, ...). No external reward, no goal observed.
  max_episode_steps: 300
