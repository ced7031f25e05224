# MAX's model on discrete envs: the supplement's chain runs MAX with a static deterministic ensemble.
# Chosen by method=max when env.family is discrete; select it yourself with model=ensemble.
defaults:
  - ensemble
