# No exploration policy and no exploration stage: experiment=transfer trains the task agent alone
# (method=sac, psne, rnd_bonus). experiment=explore refuses it.
_target_: null
name: none
