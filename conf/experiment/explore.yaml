# Pure exploration: act with the policy, add to the buffer, refit the model every k steps, log coverage.
name: explore
episodes: 30              # discrete envs: stop after this many episodes...
stop_when_complete: true  # ...or as soon as every (state, action) transition has been tried
