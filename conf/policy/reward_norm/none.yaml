# The intrinsic reward as the reward gives it (the published procedure). hx.rewards.normalization.
kind: none
gamma: 0.99
