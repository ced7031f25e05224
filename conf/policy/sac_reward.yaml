# Reactive exploration (continuous envs): SB3 SAC acting in the real env with its reward replaced by
# the current model's intrinsic reward (a reward wrapper, read at step time); the model is refit
# every model.fit.every steps. The default policy of method=rnd.
defaults:
  - agent: max                # MAX's agent: normalized states, actor penalty, clipping (conf/policy/agent)
  - _self_
_target_: hx.policies.sac_reward.RewardSAC
_partial_: true                # model, reward and device come from the run
name: sac_reward
sac: ${sac}
train_freq: 1                  # env steps between SB3 updates
gradient_steps: 1              # SB3 updates each time
seed: ${seed}
