# The exploration agent as MAX trains it ([max] sac.py; hx.policies.explore_sac, docs/fidelity.md).
# policy/agent=sb3 switches all three off (SB3's SAC as it is).
normalize_states: true   # the agent reads states normalized with the dynamics model's normalizer
policy_penalty: 1.0e-3   # + w * (mean(mu^2) + mean(log_std^2)) of the pre-tanh policy in the actor loss
grad_clip: 5.0           # clip every gradient element of actor and critics to +-5; null: none
