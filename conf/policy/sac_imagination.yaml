# MAX-style exploration policy (continuous envs): after every refit and at every episode start, an
# SB3 SAC trained on the real buffer relabelled with the intrinsic reward, then in imagination -
# n_actors parallel rollouts of `horizon` steps in the sampled models, the next state from one
# randomly chosen model. The schedule's sizes come from the scale preset; the procedure's choices
# below are MAX's by default (docs/fidelity.md has the source and the other value of each).
defaults:
  - agent: max                # MAX's agent: normalized states, actor penalty, clipping (conf/policy/agent)
  - reward_norm: none          # the intrinsic reward as given; return_std: scale-free (conf/policy/reward_norm)
  - _self_
_target_: hx.policies.sac_imagination.ImaginationSAC
_partial_: true                # spaces, model, reward and device come from the run
name: sac_imagination
sac: ${sac}                    # SAC hyper-parameters: the method's row of Table 1 (conf/sac)
n_actors: ${scale.imagination.n_actors}
horizon: ${scale.imagination.horizon}
episodes: ${scale.imagination.episodes}
random_episodes: ${scale.imagination.random_episodes}
updates_per_episode: ${scale.imagination.updates_per_episode}
real_updates: ${scale.imagination.real_updates}
fresh_agent: ${scale.imagination.fresh_agent}
start: current                 # current: all actors at the real state (MAX); buffer: random buffer states
reset_replay: true             # empty SAC's replay after the real updates (MAX); false: keep them
deterministic: true            # act in the real env with the mean action (MAX); false: sample
resample: step                 # step: new models at every imagined step (authors); retrain: once per retraining
retrain_each_episode: true     # retrain at every real episode start too (MAX); false: after refits only
real_transitions: all          # all: the reactive updates see every real transition (MAX); whole_rows: rows of n_actors
follow: member                 # member: each actor follows one random model (MAX); mean: the models' mean (authors, some versions)
next_state: sample             # sample: a Gaussian model's imagined s' drawn from it (MAX); mean: its mean
seed: ${seed}
