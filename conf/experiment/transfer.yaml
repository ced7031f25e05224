# @package _global_
# Policy transfer [supp A.4]: explore (or reuse an exploration run), then a fresh SB3 SAC on the env's
# external reward, its actor initialized from the exploration policy. The default experiment of
# env=halfcheetah. Sizes below are the paper's; scale presets may set scale.transfer.* instead.
defaults:
  - /sac@transfer.agent: sac_v1   # the task agent's SAC set: sac@transfer.agent=exp for Table 2's other row

experiment:
  _target_: hx.experiments.transfer.Transfer   # the class that checks, counts and runs it (hx.experiments.base)
  name: transfer
  explore_run_id: null    # an earlier exploration run's MLflow id: reuse its policy.zip, skip exploring
  # The exploration stage, as experiment=explore:
  steps: ${oc.select:scale.transfer.explore_steps,10000}
  warmup_steps: 256       # its random warm-up before the first refit
  log_every: ${oc.select:scale.transfer.log_every,250}
  # Diagnostics of both stages (docs/diagnostics.md):
  train_log_every: 1000   # env steps between logged SAC losses (sac/explore/*, sac/task/*, psne/*, rnd_bonus/*)
  video: false            # record an episode of the exploration and of the task policy (artifacts video/); needs moviepy
  video_length: 0         # frames per video at most (0: the whole episode)

transfer:
  agent:                  # on top of the chosen set:
    hidden_sizes: ${sac.hidden_sizes}   # the exploration actor's sizes, so that its weights fit
    buffer_size: ${oc.select:scale.transfer.buffer_size,1000000}
  warmup: true            # roll the frozen exploration policy into the fresh agent's empty buffer first
  warmup_steps: ${oc.select:scale.transfer.warmup_steps,10000}
  total_steps: ${oc.select:scale.transfer.total_steps,1000000}  # exploration and warm-up included
  budget: total           # total: total_steps counts every env step, exploration included (hx's reading of
                          # the supplement); task: only the warm-up and training, so every arm gets the same
                          # task updates (the fair protocol of the transfer claims, docs/fidelity.md)
  eval_every: ${oc.select:scale.transfer.eval_every,10000}      # env steps between evaluations
  eval_episodes: ${oc.select:scale.transfer.eval_episodes,5}    # deterministic-policy episodes each
