# hx's Optuna sweeper (hx.tune, docs/tuning.md): one search (an Optuna study) per search_by value; each trial samples
# `search` and runs one job per combination of the other swept params, through hydra/launcher.
_target_: hydra_plugins.hx_tune.hx_optuna_sweeper.HxOptunaSweeper
n_trials: 20             # COMPLETE trials per search; a rerun reopens the search and adds the missing ones
search: {}               # name: {key (default: the name), low, high, log: true, when: <key set where it matters>}
params: {}               # sweep params, as hydra.sweeper.params of the basic sweeper; the command line wins
search_by: [method]      # one search per value (combination) of these keys
study_name: "{sweep}-{search}"  # the search's name in the storage (Optuna's study_name); {sweep}: experiment.sweep;
                                # {search} (or {method}, ...): the search_by values
storage: null            # null: optuna.db beside a sqlite MLflow store, else <launch dir>/optuna.db
direction: maximize
sampler: tpe             # tpe | random; seeded with sampler_seed + the trials already in the search
sampler_seed: 0
n_startup_trials: 5      # TPE: random trials before it models the objective
normalize: gap           # gap | ratio | none: each job's value against a reference job (hx.tune.score)
baseline: [method=random]  # the reference job's overrides (run once per search and env, kept in the search)
trials_per_batch: 1      # trials per search launched together (their jobs in one launcher call)
max_failures: 3          # a search stops after this many failed trials in one sweep
heartbeat_interval: 60   # s; null: none (then a killed sweep's trials stay RUNNING)
grace_period: 600        # s without a heartbeat before a RUNNING trial is failed and queued again
