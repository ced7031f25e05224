# No exploration policy: the task agent alone (the SAC baseline, method=sac; experiment=transfer).
_target_: null
name: sac
