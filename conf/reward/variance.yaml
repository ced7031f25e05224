# Ensemble variance, summed over state dims (ours, Disagreement). hx.rewards.variance.Variance.
_target_: hx.rewards.variance.Variance
name: variance
# next_state: variance of the predicted next states in env units (the authors' code);
# output: in the model's normalized output space (docs/fidelity.md). Same thing on the chain.
space: next_state
