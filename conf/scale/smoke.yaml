# @package _global_
# Seconds, for tests: tiny models, searches and SAC schedules, same code path. Family-specific
# sizes are in conf/scale_family/smoke_<family>.yaml.
scale:
  name: smoke
  mcts_iterations: 4
  mcts_rollouts: 3
  imagination:
    n_actors: 8
    horizon: 5
    episodes: 2
    random_episodes: 1
    updates_per_episode: 2
    real_updates: 2
    fresh_agent: true
experiment:
  episodes: 2
