# @package env
# Set by continuous-control envs. Methods read it to pick family-specific parts.
family: continuous
