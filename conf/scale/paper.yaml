# @package _global_
# The supplement's sizes (the default). Model sizes come from the model and env configs.
scale:
  name: paper
  mcts_iterations: 25
  mcts_rollouts: 10
  imagination:              # MAX's schedule after every refit (docs/methods.md section 3)
    n_actors: 128
    horizon: 50
    episodes: 50
    random_episodes: 3
    updates_per_episode: 50
    real_updates: 100
    fresh_agent: true
