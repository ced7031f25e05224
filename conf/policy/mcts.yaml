# MCTS over the sampled models (discrete envs): a fresh tree each real step from a freshly sampled
# ensemble, UCB-1, act by the best root child, as the supplement describes. Defaults here go past
# the supplement's stall near 0.9 (docs/methods.md section 3): leaves scored by their exact best return
# in the sampled models to the episode's end, max backups. policy=mcts_supplement is the literal recipe.
_target_: hx.policies.mcts.MCTSPolicy
name: mcts
iterations: ${scale.mcts_iterations}
rollouts: ${scale.mcts_rollouts}
depth: null            # rollout / lookahead length; null = to the end of the episode
c: 1.4142135623730951  # UCB-1 exploration constant (sqrt 2)
backup: max            # mean | max (max keeps rare novelty: docs/methods.md section 3)
normalize_q: false     # min-max normalize children's Q inside UCB
gamma: 1.0
leaf: values           # rollouts (random trajectories, the supplement) | values (exact best return in the models)
seed: ${seed}
