# @package _global_
# scale=small on the chain: smaller members.
model:
  ensemble_size: 5
  hidden_sizes: [128, 128]
