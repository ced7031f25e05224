# Jensen-Renyi divergence (order 2) of the members' Gaussians: MAX on continuous envs. Needs max_ensemble.
_target_: hx.rewards.jrd.JRD
name: jrd
