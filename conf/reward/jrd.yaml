# Jensen-Renyi divergence (order 2) of the members' Gaussians: MAX on continuous envs. Needs max_ensemble.
_target_: hx.rewards.jrd.JRD
name: jrd
# MAX's renyi_decay: every predicted variance v becomes exp(max_log_var) - decay * (exp(max_log_var) - v)
# before the divergence. 1.0 = the exact divergence of the raw variances (docs/fidelity.md).
decay: 0.1
max_log_var: -1.0
