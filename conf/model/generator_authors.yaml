# The generator as the authors' public code builds and trains it (neale/hypergan_rl at f4f9139 /
# d9f5f35, the "32i16h" runs; docs/generator_authors.md): one 32-d code shared by all layer
# generators, one hidden layer of 16 LeakyReLU units, no biases, orthogonal init; LeakyReLU target
# nets; their two-draw SVGD step with its sign (svgd_batch_values, descended: the kernel term
# attracts), bandwidth median / log m, alpha 1e-3; Adam lr 2e-4 with coupled weight decay 1e-5;
# generator gradients clipped to +-4 by value. Sizes of the target net and the fit schedule stay
# the scale's.
#   hx-run env=acrobot method=ours model=generator_authors
defaults:
  - generator
  - _self_
z_dim: 32
generator_hidden: [16]
z_sharing: shared
generator_activation: leaky_relu
generator_bias: false
generator_init: orthogonal
activation: leaky_relu
svgd: paired
bandwidth: median_log
repulsion: 1.0e-3
likelihood_scale: 1.0
lr: 2.0e-4
weight_decay: 1.0e-5
decoupled_weight_decay: false   # torch.optim.Adam(weight_decay=1e-5): L2 added to the gradient
grad_clip: 4.0
