# The paper's model: per-layer generators (z in R^32 -> 64 ReLU -> 64 ReLU -> in*out + out), an
# independent z per layer, a fresh ensemble of ensemble_size models sampled at every env step,
# trained by amortized SVGD (docs/methods.md section 1). hx.models.generator.Generator.
defaults:
  - ensemble
  - _self_
_target_: hx.models.generator.Generator
name: generator
z_dim: 32
generator_hidden: [64, 64]
repulsion: 1.0e-3        # alpha: SVGD's repulsive weight (0 = off). 0.03 kept more spread on the chain's
                         # visited transitions than off them; see docs/chain.md
likelihood_scale: 1.0    # beta: log p = -beta * MSE on the minibatch
# fSVGD-style prior on the env's whole input set (discrete envs only): SVGD on every (state, action)
# input towards N(0, .) predictions, so the models stay apart where there is no data; the repulsion
# then acts there (prior_repulsion) and `repulsion` is unused. none: the supplement's SVGD on the
# minibatch alone. The env chooses (env.generator_prior): the chain picks domain, chain_supplement
# and the continuous envs none. docs/chain.md, "The generator on the chain".
prior_points: ${oc.select:env.generator_prior,none}   # none | domain
prior_repulsion: 1.0e-3  # alpha on the domain points
prior_scale: 0.1         # beta0: the prior's weight, relative to likelihood_scale
# Function-space SVGD (docs/methods.md section 1), an alternative to the amortized step above:
# one kernel on the minibatch plus measurement points, the posterior's score there - the prior
# N(0, prior_std^2) on each normalized prediction plus the minibatch likelihood N(y, noise_std^2)
# scaled by N / n, so every transition counts. repulsion is then SVGD's own weight (1.0);
# likelihood_scale and prior_* are unused. Not yet measured on the chain sweep or the continuous envs.
svgd: amortized          # amortized | functional
noise_std: 0.1           # the likelihood's std, normalized output units (functional)
prior_std: 1.0           # the prior's std of a normalized prediction (functional)
measurement: box         # box (uniform around the buffer's range; any env) | domain (finite envs)
measurement_points: 64   # inputs a box step draws
box_margin: 0.5          # the box's widening on each side, as a fraction of the data's range
kernel: joint            # joint (one RBF kernel on all the points, fSVGD) | pointwise (one per point)
likelihood: minibatch    # minibatch (x N / n) | domain (exact: every transition, summed on the domain points)
