# @package _global_
# The ant in the same 7-cell U-maze with gymnasium-robotics' AntMaze geometry: 4-unit cells, walls 2
# high (the ant climbs onto them now and then), +-1 unit of start noise, no observation noise. hx's
# Ant Maze before it took MAX's geometry (docs/fidelity.md, "Ant Maze"; docs/results.md has its numbers).
defaults:
  - antmaze
  - _self_

env:
  name: antmaze_wide
  cell_size: 4.0
  wall_height: 2.0
  position_noise: 0.25
  reset_noise_scale: 0.0
  obs_noise: 0.0
