# @package _global_
# A small deterministic 2-D grid world (hx.envs.grid.GridEnv): the second finite env, not one of the
# paper's; it shows that a finite env is one class and this yaml. Coverage: (cell, move) pairs tried
# and cells visited, logged after every episode, as on the chain.
defaults:
  - override /family: discrete
  - override /policy: mcts

env:
  name: grid
  id: hx/Grid-v0
  entry_point: hx.envs.grid:GridEnv   # the env's class: hx/envs registers id -> entry_point (and max_episode_steps)
  # Every key but name, id, family and explore is passed to gymnasium.make(id, ...).
  width: 5
  height: 5
  layout_seed: 0        # seeds the per-cell permutation of which action makes which move
  episode_length: null  # null: 2 * (width + height)
  # model=generator's SVGD variant, as on the chain (conf/env/chain.yaml): function-space SVGD on
  # every (cell, action) input with the exact likelihood of every transition.
  generator:
    svgd: functional
    measurement: domain
    kernel: pointwise
    likelihood: domain
    repulsion: 1.0

# The chain's model recipe (conf/env/chain.yaml): members predict the next cell's one-hot, refit
# with 10 minibatch steps after every env step.
model:
  ensemble_size: 5
  hidden_sizes: [128, 128]
  activation: tanh
  target: next_state
  normalize: false
  lr: 1.0e-3
  weight_decay: 1.0e-6
  decoupled_weight_decay: true
  fit:
    every: 1
    epochs: null
    steps: 10
    batch_size: 64
    from_scratch: false
    bootstrap: false
