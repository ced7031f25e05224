# @package _global_
# scale=smoke on the chain: tiny members.
model:
  ensemble_size: 3
  hidden_sizes: [32, 32]
