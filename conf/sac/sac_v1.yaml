# SAC v1's HalfCheetah hyper-parameters (Haarnoja et al. 2018): Table 1's SAC-baseline column and
# Table 2's "SAC v1" row. SB3's SAC is v2 (no value network). hx.sb3.sac_agent.SACSettings.
name: sac_v1
learning_rate: 3.0e-4
batch_size: 256
alpha: 1.0
hidden_sizes: [256, 256]
gamma: 0.99
tau: 5.0e-3
reward_scale: 5.0        # SAC v1 scales HalfCheetah's reward by 5 at alpha = 1
buffer_size: 1000000
