# Issue 22's re-measurement: the exploration agent as MAX trains it (policy/agent=max, every real
# transition in the reactive updates), at scale=small, and one ablation row per new default.
# Run: python -m hx.study run studies/fidelity2.yaml   (docs/results.md reads the exports)
name: fidelity2
export: results/fidelity2
common: [scale=small]
groups:
  - name: antmaze            # the new defaults, 3 seeds
    grid: {env: [antmaze], seed: [0, 1, 2], method: [ours, max, disagreement]}
  - name: antmaze_raw_states # ablation: the agent reads raw states (hx's earlier default)
    grid: {env: [antmaze], seed: [0, 1, 2], method: [ours, max]}
    overrides: [policy.agent.normalize_states=false]
  - name: acrobot
    grid: {env: [acrobot], seed: [0, 1, 2], method: [ours, max, disagreement]}
  - name: antmaze_no_penalty # ablation, seed 0: no actor penalty
    grid: {env: [antmaze], seed: [0], method: [ours, max]}
    overrides: [policy.agent.policy_penalty=0.0]
  - name: antmaze_no_clip    # ablation, seed 0: no gradient clipping
    grid: {env: [antmaze], seed: [0], method: [ours, max]}
    overrides: [policy.agent.grad_clip=null]
  - name: antmaze_whole_rows # ablation, seed 0: the newest N mod n_actors real transitions dropped
    grid: {env: [antmaze], seed: [0], method: [ours, max]}
    overrides: [policy.real_transitions=whole_rows]
  - name: antmaze_authors   # the authors' generator (model=generator_authors) beside the default, seed 0
    grid: {env: [antmaze], seed: [0], method: [ours]}
    overrides: [model=generator_authors]
