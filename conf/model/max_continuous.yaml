# MAX's model on continuous envs: the probabilistic ensemble. Chosen by method=max there.
defaults:
  - max_ensemble
