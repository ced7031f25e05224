# MAX's probabilistic ensemble trained as MAX's own code trains it (main.py's defaults): Adam lr 1e-3,
# no weight decay, every gradient element clipped to +-5, MAX's layer init. model=max_ensemble keeps
# the supplement's "lr 1e-4, weight decay 1e-5" for every method (docs/fidelity.md).
#   hx-run env=antmaze method=max model=max_ensemble_code
defaults:
  - max_ensemble
  - _self_
name: max_ensemble
lr: 1.0e-3
weight_decay: 0.0
grad_clip: 5.0
init: max
