# Ensemble variance, summed over state dims (ours, Disagreement). hx.rewards.variance.Variance.
_target_: hx.rewards.variance.Variance
name: variance
