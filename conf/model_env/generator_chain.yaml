# @package model
# The generator on the chain (env=chain; env=chain_supplement keeps the supplement's plain SVGD).
# Amortized SVGD on the minibatch alone lets the shared generator collapse the models' spread off the
# data with the spread on it: on 300 transitions of states 0-19, after 1000 steps, the variance of
# the predictions (summed over the 40 dims) fell from 0.056 to 0.006 on the unvisited states with
# repulsion 0, and stayed 0.03 on the visited ones with repulsion 1e-3 (a static ensemble: 0.086 and
# 0.0005). SVGD on every (state, action) input towards a N(0, .) prior keeps the unvisited spread
# (0.49) while the visited one collapses (0.0023); the minibatch repulsion is then off. README, "Chain".
prior_points: domain
prior_repulsion: 1.0e-3
prior_scale: 0.1
repulsion: 0.0
