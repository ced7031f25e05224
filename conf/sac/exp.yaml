# SAC hyper-parameters of the exploration policies (Shyam et al. 2019): Table 1's columns ours, MAX,
# Disagreement, ICM, and Table 2's "exp" row. hx.sb3.sac_agent.SACSettings.
name: exp
learning_rate: 1.0e-3
batch_size: 4096
alpha: 0.02              # entropy temperature, SB3's ent_coef ("auto" learns it)
hidden_sizes: [256, 256]
gamma: 0.99
tau: 5.0e-3
reward_scale: 1.0        # factor on the reward SB3 sees
buffer_size: 1000000
