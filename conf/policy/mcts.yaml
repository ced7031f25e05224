# MCTS over the sampled models (discrete envs), as the supplement describes: a fresh tree each real
# step, `iterations` x `rollouts` random trajectories in the models, UCB-1, act by the best root child.
_target_: hx.policies.mcts.MCTSPolicy
name: mcts
iterations: ${scale.mcts_iterations}
rollouts: ${scale.mcts_rollouts}
depth: 10              # rollout length; null = to the end of the episode
c: 1.4142135623730951  # UCB-1 exploration constant (sqrt 2)
backup: mean           # mean | max (max keeps rare novelty: REFERENCE.md section 3)
normalize_q: false     # min-max normalize children's Q inside UCB
gamma: 1.0
leaf: rollouts         # rollouts (the supplement) | values (exact best return in the sampled models)
seed: ${seed}
