# Parameter-space noise for the task agent's actor (Plappert et al. 2017; supplement A.3): the agent
# acts with a perturbed copy of its actor whose noise scale tracks a target action-space distance.
# hx.task_agents.psne.PSNE.
_target_: hx.task_agents.psne.PSNE
name: psne
initial_std: 0.1        # sigma at the start
target_distance: 0.2    # delta: the action-space RMS distance the noise should induce
adaptation: 1.01        # sigma is divided / multiplied by this at each adaptation
adapt_every: 50         # env steps between adaptations
resample_every: 1000    # env steps between fresh perturbations (about one HalfCheetah episode)
distance_batch: 256     # recent replay states the distance is measured on
