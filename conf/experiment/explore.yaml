# Pure exploration: act with the policy, add to the buffer, refit the model every k steps, log coverage.
# The class that checks, counts and runs it (hx.experiments.base) is the env family's loop, which
# conf/family/<family>.yaml names in env.explore: ExploreDiscrete (explore_discrete.py) on finite envs,
# ExploreContinuous (explore_continuous.py) on continuous ones (docs/architecture.md, "How an experiment runs").
_target_: ${env.explore}
name: explore
# Discrete envs (the chain), counted in episodes:
episodes: 30              # stop after this many episodes...
stop_when_complete: true  # ...or as soon as every (state, action) transition has been tried
# Continuous envs, counted in environment steps [supp A.2, A.3; max]:
steps: 10000              # real steps in all, the warm-up included
warmup_steps: 256         # uniformly random actions before the first refit (MAX: 256)
log_every: 250            # env steps between logged coverage values (and at the last step)
# Diagnostics (docs/diagnostics.md):
train_log_every: 250      # env steps between logged SAC losses (sac/explore/*): one value per key per interval
video: false              # record an episode of the final policy (MLflow artifact video/); needs moviepy
video_length: 0           # frames per video at most (0: the whole episode)
