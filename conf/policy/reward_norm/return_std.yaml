# The intrinsic reward divided by the running std of its discounted return, as Pathak et al.'s and
# Burda et al.'s codes do (hx.rewards.normalization; docs/fidelity.md): the learner's signal no
# longer depends on the reward's units, so methods compare at one entropy weight. The fair protocol
# of the A.2 claims (studies/claims.yaml) uses it for every model-based method.
kind: return_std
gamma: 0.99                    # the return's discount (Pathak et al.'s intrinsic gamma)
