# @package _global_
# The 40-state chain of the supplement (NChain-v0 made longer and deterministic): docs/methods.md section 4.
defaults:
  - override /family: discrete
  - override /policy: mcts

env:
  name: chain
  id: hx/Chain-v0
  entry_point: hx.envs.chain:ChainEnv   # the env's class: hx/envs registers id -> entry_point (and max_episode_steps)
  # Every key but name, id and family is passed to gymnasium.make(id, ...).
  n_states: 40
  layout_seed: 0        # seeds the fixed per-state flip of which action moves right
  episode_length: null  # null: n_states + 9
  # model=generator's SVGD variant here (not passed to gymnasium.make; conf/model/generator.yaml reads
  # it): function-space SVGD on the chain's 80 (state, action) inputs, one kernel per input, with the
  # exact likelihood of every transition and a N(0, 1) prior on each prediction, so the models
  # settle where there is data and stay apart where there is none (docs/chain.md). The supplement's
  # amortized step on the minibatch: env=chain_supplement, or model.svgd=amortized.
  generator:
    svgd: functional
    measurement: domain
    kernel: pointwise
    likelihood: domain
    repulsion: 1.0

# The supplement's chain models: E=5, 4 layers of 256, tanh, weight decay 1e-6 (decoupled:
# docs/methods.md section 1); models predict the next state's one-hot. The supplement fits "10 epochs"
# with lr 1e-4 after every step, which is quadratic in the run's length (docs/methods.md section 3);
# hx fits 10 minibatch steps per env step instead, with lr 1e-3 to make up for ~100x fewer updates
# (measured: with lr 1e-4 the same schedule learns too slowly to leave the frontier).
# env=chain_supplement is the supplement's literal recipe.
model:
  ensemble_size: 5
  hidden_sizes: [256, 256, 256, 256]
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
