# Forward-model prediction error of the members' mean on the observed transition, in the model's
# normalized output space (ICM). Needs s'; any model, E >= 1. hx.rewards.icm.ICM.
_target_: hx.rewards.icm.ICM
name: icm
