# @package env
# Set by discrete-action envs (the chain). Methods read it to pick family-specific parts.
family: discrete
