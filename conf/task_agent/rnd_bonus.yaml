# The task agent's reward plus an RND bonus (Burda et al. 2018; supplement A.3): SB3 SAC trains on
# r + bonus_scale * rnd(s'), RND's predictor refit on the visited next states as reward.fit says.
# Needs reward=rnd (method=rnd_bonus picks it). hx.task_agents.rnd_bonus.RNDBonusAgent.
_target_: hx.task_agents.rnd_bonus.RNDBonusAgent
name: rnd_bonus
# Weight of the bonus against the task reward. The supplement does not give it; 1 is hx's choice
# (HalfCheetah's task reward is O(1) per step, the standardized RND error too).
bonus_scale: 1.0
