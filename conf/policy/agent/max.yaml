# The exploration agent as MAX trains it ([max] sac.py; hx.sb3.explore_sac, docs/fidelity.md).
# policy/agent=sb3 switches all three off (SB3's SAC as it is).
normalize_states: true   # the agent reads states normalized with the dynamics model's normalizer
policy_penalty: 1.0e-3   # + w * (mean(m^2) + mean(l^2)) in the actor loss; 0: none
penalty_form: max        # m = tanh(mu), l = MAX's tanh-rescaled log-std (MAX's sac.py); pre_tanh: mu and SB3's clamped log-std
grad_clip: 5.0           # clip every gradient element of actor and critics to +-5; null: none
batched_critics: true    # the twin critics as one batched module (the same functions, faster); false: SB3's separate MLPs
