# Differentiable disagreement [supp A.2; Pathak et al. 2019] (continuous envs): no RL reward and no
# critic. After every refit, `updates` gradient steps of an SB3 SAC agent's actor on the intrinsic
# reward at (s, pi(s)) - the ensemble variance - back-propagated through the frozen sampled models,
# from `batch_size` real states of the buffer (docs/methods.md section 3). The actor's sizes and
# learning rate are the method's Table 1 row (conf/sac), so experiment=transfer copies it as it
# copies sac_imagination's. A scale preset may size the schedule under scale.diff.{updates,batch_size}.
defaults:
  - reward_norm: none          # the reward as given; return_std: scale-free (conf/policy/reward_norm)
  - _self_
_target_: hx.policies.disagreement_diff.DifferentiableDisagreement
_partial_: true                # spaces, model, reward and device come from the run
name: disagreement_diff
sac: ${sac}                    # the actor: hidden sizes and learning rate of the method's Table 1 row
updates: ${oc.select:scale.diff.updates,100}        # actor gradient steps after every refit
batch_size: ${oc.select:scale.diff.batch_size,256}  # real start states per gradient step
horizon: 1                     # imagined steps per start state (>1: sum of rewards along the rollout)
entropy_coef: 1.0e-3           # weight of log pi(a|s) in the loss; small: it faces a one-step reward
normalize_states: true         # the actor reads states normalized by the model's normalizer (as MAX's agents)
start: buffer                  # buffer: start states drawn from the whole buffer (Pathak et al.); current: all at the real state (as the SAC agent)
deterministic: false           # false: act with a sampled action (Pathak et al.); true: the mean action (as the SAC agent)
seed: ${seed}
