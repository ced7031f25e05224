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
# The env may choose the SVGD variant (env.generator: a mapping of the keys below): the chain picks
# the function-space step with the exact likelihood (conf/env/chain.yaml, docs/chain.md);
# chain_supplement and the continuous envs keep the supplement's amortized step on the minibatch.
repulsion: ${oc.select:env.generator.repulsion,1.0e-3}  # alpha: SVGD's repulsive weight (0 = off)
likelihood_scale: 1.0    # beta: log p = -beta * MSE on the minibatch (amortized)
# fSVGD-style prior on the env's whole input set (amortized, discrete envs only): a second SVGD step
# on every (state, action) input towards N(0, .) predictions, so the models stay apart where there
# is no data; the repulsion then acts there (prior_repulsion) and `repulsion` is unused. none: the
# supplement's SVGD on the minibatch alone. docs/chain.md, "The generator on the chain".
prior_points: ${oc.select:env.generator.prior_points,none}   # none | domain
prior_repulsion: 1.0e-3  # alpha on the domain points
prior_scale: 0.1         # beta0: the prior's weight, relative to likelihood_scale
# Function-space SVGD (docs/methods.md section 1): one SVGD step on measurement points with the
# posterior's score there - the prior N(0, prior_std^2) on each normalized prediction plus the
# Gaussian likelihood N(y, noise_std^2) of all N transitions (estimated from the minibatch x N / n,
# or exact, summed on a finite env's domain points). repulsion is then SVGD's own weight (1.0);
# likelihood_scale and prior_* are unused.
svgd: ${oc.select:env.generator.svgd,amortized}   # amortized | paired (the authors' code: attracts) | paired_repel (SVGD's sign) | functional
noise_std: 0.1           # the likelihood's std, normalized output units (functional)
prior_std: 1.0           # the prior's std of a normalized prediction (functional)
measurement: ${oc.select:env.generator.measurement,box}   # box (around the buffer's range; any env) | domain (finite envs)
measurement_points: 64   # inputs a box step draws
box_margin: 0.5          # the box's widening on each side, as a fraction of the data's range
kernel: ${oc.select:env.generator.kernel,joint}   # joint (one RBF kernel on all the points) | pointwise (one per point)
likelihood: ${oc.select:env.generator.likelihood,minibatch}   # minibatch (x N / n) | domain (exact, finite envs)
# The authors' own generator (neale/hypergan_rl; docs/generator_authors.md), one option each; the
# defaults are the supplement's text. model=generator_authors composes the authors' values.
z_sharing: per_layer     # per_layer: an independent z per layer generator (supplement) | shared: one z for all (authors)
generator_activation: relu   # the generators' hidden activation: relu (supplement) | leaky_relu (authors)
generator_bias: true     # biases in the generators' own linear layers (authors: false); target layers keep theirs
generator_init: torch    # torch: nn.Linear's, heads scaled to nn.Linear's spread | orthogonal (authors, gain 1)
bandwidth: median        # SVGD kernel: median (h = median squared distance) | median_log (median / log m, authors)
# grad_clip (from model=ensemble, null here): every gradient element clipped to +-grad_clip, as the
# authors' clip_grad_value_ on the generators (4 in their generator runs).
