# The task agent's reward plus an RND bonus (Burda et al. 2018; supplement A.3): in experiment=transfer
# SB3 SAC trains from scratch on r + bonus_scale * rnd(s'), RND's predictor refit on the visited next
# states as reward.fit says. No exploration stage (like policy=sac). hx.policies.rnd_bonus.RNDBonus.
_target_: null          # not an exploration policy: it changes the task agent's reward
name: rnd_bonus
# Weight of the bonus against the task reward. The supplement does not give it; 1 is hx's choice
# (HalfCheetah's task reward is O(1) per step, the standardized RND error too).
bonus_scale: 1.0
