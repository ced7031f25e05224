# @package env
# Set by finite envs (a finite state set, discrete actions: the chain, the grid; hx.envs.finite.FiniteEnv).
# Methods read `family` to pick family-specific parts; `explore` is experiment=explore's loop here.
family: discrete
explore: hx.experiments.explore_discrete.ExploreDiscrete
