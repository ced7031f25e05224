# @package _global_
# The supplement's learning-rate search [supp A.1]: a search (an Optuna study) per method of its learning rates across the exploration tasks.
# docs/tuning.md: what is searched, the objective, the storage, resuming, clusters.
#   hx-run -m paper=lr_search                      (rerun the same command to resume the searches)
#   hx-run -m paper=lr_search scale=smoke          (2 trials per method, seconds per job)
#   hx-report lr                                        (the best values per method)
defaults:
  - override /experiment: explore   # the loop it sweeps (conf/experiment/)
  - override /hydra/sweeper: hx_optuna
  - _self_

experiment:
  sweep: lr_search
  trials: {paper: 20, small: 10, smoke: 2}   # COMPLETE trials per method, by scale (else 20)

hydra:
  sweeper:
    n_trials: ${oc.select:experiment.trials.${scale.name},20}
    study_name: "lr_search-{search}-${scale.name}"
    # Bounds: a decade or more either side of the published values (the supplement gives none):
    # models 1e-4 [supp A.1] (MAX's code 1e-3), SAC 1e-3 (Table 1) and 3e-4 (SAC v1), RND 1e-4.
    # A key is searched for the jobs whose config sets `when` (default: the key).
    search:
      model_lr: {key: model.lr, low: 1.0e-5, high: 1.0e-2, when: model._target_}  # a model is built
      reward_lr: {key: reward.lr, low: 1.0e-5, high: 1.0e-2}                     # RND's predictor
      sac_lr: {key: sac.learning_rate, low: 1.0e-4, high: 1.0e-2, when: policy.sac}  # SAC-based policies
    params:
      method: ours,max,disagreement,icm
      env: acrobot,antmaze,hand_block
      seed: 0
