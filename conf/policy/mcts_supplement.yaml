# The supplement's MCTS recipe, literally: 25 iterations x 10 random trajectories (depth 10),
# UCB-1 on mean backups, act by the best root child. Stalls near 0.9 of the chain's transitions
# (docs/methods.md section 3); policy=mcts (the default) plans past that, see docs/chain.md.
defaults:
  - mcts
  - _self_
name: mcts_supplement
depth: 10
backup: mean
leaf: rollouts
