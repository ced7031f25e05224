# @package _global_
# RND with external reward (supplement A.3, Figure 2(a)): SB3 SAC on HalfCheetah's task reward plus the
# RND exploration bonus, from scratch. method=rnd is RND's pure exploration (Figure 2(b), Ant Maze).
defaults:
  - override /model: none
  - override /reward: rnd
  - override /policy: none
  - override /task_agent: rnd_bonus
  - override /sac: sac_v1
  - override /experiment: transfer
method:
  name: rnd_bonus
