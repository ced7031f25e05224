# Jensen-Shannon divergence of the members' softmax (categorical) predictions: MAX on the chain.
_target_: hx.rewards.jsd.JSD
name: jsd
temperature: 1.0
