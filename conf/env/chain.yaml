# @package _global_
# The 40-state chain of the supplement (NChain-v0 made longer and deterministic): REFERENCE.md section 4.
defaults:
  - override /family: discrete
  - override /policy: mcts

env:
  name: chain
  id: hx/Chain-v0
  kwargs:
    n_states: 40
    layout_seed: 0        # seeds the fixed per-state flip of which action moves right
    episode_length: null  # null: n_states + 9

# The supplement's chain models: E=5, 4 layers of 256, tanh, Adam lr 1e-4, weight decay 1e-6
# (decoupled: REFERENCE.md section 1). Models predict the next state's one-hot.
model:
  ensemble_size: 5
  hidden_sizes: [256, 256, 256, 256]
  activation: tanh
  target: next_state
  normalize: false
  lr: 1.0e-4
  weight_decay: 1.0e-6
  decoupled_weight_decay: true
  fit:
    every: 1
    epochs: null
    steps: 10
    batch_size: 64
    from_scratch: false
    bootstrap: false
