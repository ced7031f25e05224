# @package _global_
# MAX's Ant Maze: the ant in a 7-cell U-maze with MAX's geometry (2-unit cells, 6-unit walls), MAX's
# reset and observation noise, and MAX's cell count. hx.envs.antmaze; docs/fidelity.md, "Ant Maze".
defaults:
  - override /family: continuous
  - override /policy: sac_imagination

env:
  name: antmaze
  id: hx/AntMaze-v0
  entry_point: hx.envs.antmaze:AntMazeExploreEnv   # the env's class: hx/envs registers id -> entry_point (and max_episode_steps)
  requires: [gymnasium_robotics]
  # Number and fraction of the 7 open cells the torso (obs[0:2] = x, y from the start) has been in.
  metric:
    _target_: hx.envs.antmaze.AntMazeCoverage
    cell_size: ${..cell_size}   # the env's own, below
  # Every other key is passed to gymnasium.make(id, ...). No external reward, no goal observed.
  max_episode_steps: 300
  cell_size: 2.0           # MAX's ant_maze.xml: 2 x 2 blocks
  wall_height: 6.0         # ... 6 high: the ant cannot climb them
  position_noise: 0.0      # start x, y noise in cells (MAX's is the ant's reset noise below)
  reset_noise_scale: 0.1   # MAX's reset_model: U(-0.1, 0.1) on positions, 0.1 N(0, 1) on velocities
  obs_noise: 0.02          # MAX's README runs the ant with env_noise_stdev=0.02
