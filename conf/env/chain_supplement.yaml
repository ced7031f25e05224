# @package _global_
# The chain with the supplement's literal recipe: lr 1e-4, 10 epochs of fitting (minibatch 64) after
# every env step, and MCTS with 25 x 10 random rollouts of depth 10 on mean backups. Slow (the fit is
# quadratic in the run's length) and stalls near 0.9 of the transitions (docs/methods.md section 3).
defaults:
  - chain
  - override /policy: mcts_supplement
  - _self_

env:
  generator: null         # the generator's plain amortized SVGD on the minibatch (the supplement)

model:
  lr: 1.0e-4
  fit:
    epochs: 10
    steps: null
