# @package env
# Set by continuous-control envs (acrobot, antmaze, antmaze_wide, hand_block, halfcheetah). Methods
# read `family` to pick family-specific parts.
family: continuous
# The class of experiment=explore's loop on these envs: conf/experiment/explore.yaml's _target_ is
# ${env.explore} (docs/architecture.md, "How an experiment runs").
explore: hx.experiments.explore_continuous.ExploreContinuous
