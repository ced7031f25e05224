# MAX's reward on continuous envs: Jensen-Renyi divergence. Chosen by method=max.
defaults:
  - jrd
