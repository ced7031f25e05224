# MAX's probabilistic ensemble: each member outputs a diagonal Gaussian, log-variance bounded to
# [-5, -1] by -5 + 4*sigmoid(raw), Gaussian NLL, swish. hx.models.max_ensemble.MaxEnsemble.
defaults:
  - ensemble
  - _self_
_target_: hx.models.max_ensemble.MaxEnsemble
name: max_ensemble
activation: swish
