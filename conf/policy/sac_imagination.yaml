# MAX-style exploration policy (continuous envs): after every refit, an SB3 SAC trained on the real
# buffer relabelled with the intrinsic reward, then in imagination - n_actors parallel rollouts of
# `horizon` steps in freshly sampled models, reset to real states, the next state from one randomly
# chosen model (REFERENCE.md section 3). The schedule's sizes come from the scale preset.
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
seed: ${seed}
