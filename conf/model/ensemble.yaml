# Static deterministic ensemble (ICM, Disagreement; MAX on the chain): E MLPs stored as stacked
# weights (E, in, out) and run as one batched matmul per layer. hx.models.ensemble.Ensemble.
# Values here are the supplement's continuous-control sizes; an env may override them (the chain does).
_target_: hx.models.ensemble.Ensemble
_partial_: true          # obs_dim, act_dim and device come from the env when the run builds it
name: ensemble
ensemble_size: 32
hidden_sizes: [512, 512, 512, 512]
activation: relu
target: delta            # delta: normalized s' - s (docs/methods.md section 1); next_state: s' itself
normalize: true
lr: 1.0e-4
weight_decay: 1.0e-5
decoupled_weight_decay: true   # AdamW; false = torch Adam's coupled L2 (erases off-data disagreement)
grad_clip: null          # clip each gradient element to +-grad_clip (MAX's code: 5); null = none (supplement)
init: torch              # torch: nn.Linear's init; max: MAX's (Xavier / Kaiming weights, zero biases)
fit:
  every: 25              # env steps between refits
  epochs: 50             # passes over the buffer per refit (or set steps and epochs: null)
  steps: null
  batch_size: 256
  from_scratch: true     # re-initialize before each refit (MAX) or continue training
  bootstrap: false       # sample with replacement instead of a per-member permutation
