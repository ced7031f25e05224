# MAX's reward on discrete envs: JSD of categorical predictions (supplement, chain). Chosen by method=max.
defaults:
  - jsd
