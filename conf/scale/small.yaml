# @package _global_
# CPU minutes: smaller models, searches and SAC schedules, same code path. Family-specific sizes
# (models, fit schedule) are in conf/scale_family/small_<family>.yaml.
scale:
  name: small
  mcts_iterations: 15
  mcts_rollouts: 8
  imagination:              # one persistent agent, trained a little after every refit
    n_actors: 32
    horizon: 25
    episodes: 4
    random_episodes: 1
    updates_per_episode: 20
    real_updates: 40
    fresh_agent: false
experiment:
  episodes: 15
