# Random network distillation (Burda et al. 2018; supplement A.3): a fixed random target net g and a
# predictor g_hat trained on the visited next states; r(s') = mean_k (g_hat(s') - g(s'))_k^2 on
# standardized (and clipped) observations. Needs no dynamics model. hx.rewards.rnd.RND.
_target_: hx.rewards.rnd.RND
_partial_: true        # the run passes obs_dim and device
name: rnd
hidden_sizes: [256, 256]  # hidden widths of g and g_hat
out_dim: 64            # k, the embedding size
activation: relu       # relu | tanh | swish
lr: 1.0e-4             # Adam learning rate of g_hat
obs_clip: 5.0          # clip of the standardized observations (Burda et al.: 5); null: no clip
fit:                   # hx.models.base.FitSchedule; Burda et al. update the predictor with the policy
  every: 1             # env steps between fits (each fit first refits the observation standardizer)
  epochs: null         # passes over the visited states per fit (set this or steps)
  steps: 1             # gradient steps per fit; the minibatch stream continues across fits
  batch_size: 256      # minibatch of visited next states
  from_scratch: false  # re-initialize g_hat (never g) and its optimizer before each fit
  bootstrap: false     # sample the fit's data with replacement
