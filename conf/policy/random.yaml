# Uniformly random actions.
_target_: hx.policies.random.RandomPolicy
name: random
seed: ${seed}
