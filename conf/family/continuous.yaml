# @package env
# Set by continuous-control envs. Methods read `family` to pick family-specific parts; `explore` is
# experiment=explore's loop here.
family: continuous
explore: hx.experiments.explore_continuous.ExploreContinuous
