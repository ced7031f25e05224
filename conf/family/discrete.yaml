# @package env
# Set by finite envs (a finite state set, discrete actions: the chain, the grid; hx.envs.finite.FiniteEnv).
# Methods read `family` to pick family-specific parts.
family: discrete
# The class of experiment=explore's loop on these envs: conf/experiment/explore.yaml's _target_ is
# ${env.explore} (docs/architecture.md, "How an experiment runs").
explore: hx.experiments.explore_discrete.ExploreDiscrete
