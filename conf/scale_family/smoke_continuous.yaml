# @package _global_
# scale=smoke on continuous envs: a few hundred real steps with tiny models and SAC.
model:
  ensemble_size: 3
  hidden_sizes: [32, 32]
  fit:
    every: 50
    epochs: null
    steps: 5
    batch_size: 64
    from_scratch: false
sac:
  batch_size: 64
  hidden_sizes: [32, 32]
  buffer_size: 10000
experiment:
  steps: 200
  warmup_steps: 50
  log_every: 50
scale:
  transfer:               # experiment=transfer at smoke scale
    explore_steps: 200
    log_every: 50
    warmup_steps: 100
    total_steps: 500
    eval_every: 100
    eval_episodes: 1
    buffer_size: 10000
transfer:                 # the task agent's batch (in explore runs this node is unused)
  agent:
    batch_size: 64
