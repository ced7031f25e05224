# The supplement's claims, each checked by hx from runs anyone can rebuild (docs/claims.md).
#
#   python -m hx.study run studies/claims.yaml --code COMMIT --seeds-first --only a2_acrobot   # 2 at a time
#   python -m hx.study status studies/claims.yaml   # where each job stands, and the time left
#   hx-report claims --page docs/claims.md                   # the verdicts, from the exports in results/
#
# The five-seed wave (issue 33): every series of every claim at 5 seeds (the chain at 10), all at one
# commit, exported to results/claims5/. A claim counts only clean runs of the commit its `code:` names
# (hx.analysis.claims), so the earlier waves' exports (results/claims/, results/fidelity2/: three seeds,
# several commits) stay in the repository for the record and are set aside. Give the runner the same
# `--code` for every group of the wave; a later commit may join only through an equivalence record
# (`python -m hx.run.equivalence A B --cases env/method ...`, docs/claims_study.md).
#
# `groups` are the runs (every combination of a grid is one hx-run job, exported to
# results/claims5/<group>/<job>.json when it finishes); a rerun skips what is exported. The order is the
# order to run them in: the claims within reach of five seeds first (Acrobot, Figure 2(b), Figure 2(a)).
# `*_fair` groups are the A.2 claims' second protocol: every method with an intrinsic reward divides it by
# the running std of its discounted return (policy/reward_norm=return_std, docs/fidelity.md).
name: claims
export: results/claims5
common: [scale=small]
groups:
  - name: a2_acrobot         # A.2 Figure 1(a), with max and random for context
    grid: {env: [acrobot], seed: [0, 1, 2, 3, 4], method: [ours, disagreement, disagreement_diff, max, random]}
    minutes: 6
  - name: a2_acrobot_fair
    grid: {env: [acrobot], seed: [0, 1, 2, 3, 4], method: [ours, disagreement, disagreement_diff, max]}
    overrides: [policy/reward_norm=return_std]
    minutes: 6
  # Seeds 5-9 where a decision is within reach but Holm's correction over the page is not: a2-acrobot-diff
  # holds at five seeds (p 6/252) but not after it, and its scale-free protocol is contradicted at five
  # (p 0.012) but not after it; a2-acrobot and fig2b hold with every seed apart (p 1/252), which survives
  # Holm's factor at 13 claims with a p (0.0476) but not at the 15 or more the wave will give. Ten seeds
  # a side can carry a p small enough to survive.
  - name: a2_acrobot_more
    grid: {env: [acrobot], seed: [5, 6, 7, 8, 9], method: [ours, disagreement, disagreement_diff]}
    minutes: 6
  - name: a2_acrobot_fair_more
    grid: {env: [acrobot], seed: [5, 6, 7, 8, 9], method: [disagreement, disagreement_diff]}
    overrides: [policy/reward_norm=return_std]
    minutes: 6
  - name: fig2b_more         # seeds 5-9 of Figure 2(b)'s claim (above)
    grid: {env: [antmaze], seed: [5, 6, 7, 8, 9], method: [ours, rnd]}
    minutes: 12
  - name: fig2b              # A.3 Figure 2(b) (and A.2 Figure 1(b)'s ours and random): pure exploration on Ant Maze
    grid: {env: [antmaze], seed: [0, 1, 2, 3, 4], method: [ours, rnd, random]}
    minutes: 15
  - name: fig2a              # A.3 Figure 2(a): RND's bonus and PSNE (ours and SAC: table2's warm-up cells)
    grid: {env: [halfcheetah], seed: [0, 1, 2, 3, 4], method: [rnd_bonus, psne]}
    overrides: [experiment=transfer]
    minutes: 60
  - name: table2             # Table 2's SAC v1 row: ours and SAC, with and without warm-up
    grid: {env: [halfcheetah], seed: [0, 1, 2, 3, 4], method: [ours, sac], transfer.warmup: [true, false]}
    overrides: [experiment=transfer, sac@transfer.agent=sac_v1]
    minutes: 40
  - name: transfer_task_budget  # the transfer claims' fair protocol: ours trains as many task steps as the baselines
    grid: {env: [halfcheetah], seed: [0, 1, 2, 3, 4], method: [ours]}
    overrides: [experiment=transfer, transfer.warmup=true, sac@transfer.agent=sac_v1, transfer.budget=task]
    minutes: 45
  - name: transfer_raw_states   # ours with raw states throughout, as the baselines read them
    grid: {env: [halfcheetah], seed: [0, 1, 2, 3, 4], method: [ours]}
    overrides: [experiment=transfer, transfer.warmup=true, sac@transfer.agent=sac_v1, policy.agent.normalize_states=false]
    minutes: 40
  - name: a2_antmaze         # A.2 Figure 1(b) (ours and random: fig2b)
    grid: {env: [antmaze], seed: [0, 1, 2, 3, 4], method: [disagreement, disagreement_diff, max]}
    minutes: 15
  - name: a2_antmaze_fair
    grid: {env: [antmaze], seed: [0, 1, 2, 3, 4], method: [ours, disagreement, disagreement_diff, max]}
    overrides: [policy/reward_norm=return_std]
    minutes: 15
  - name: a2_hand            # A.2 Figure 1(c), with max and random for context
    grid: {env: [hand_block], seed: [0, 1, 2, 3, 4], method: [ours, disagreement, disagreement_diff, max, random]}
    minutes: 15
  - name: a2_hand_fair
    grid: {env: [hand_block], seed: [0, 1, 2, 3, 4], method: [ours, disagreement, disagreement_diff, max]}
    overrides: [policy/reward_norm=return_std]
    minutes: 15
  - name: chain              # the chain: episodes to full coverage; 10 seeds, as a job takes about a minute
    grid: {env: [chain], seed: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9], method: [ours, max, disagreement]}
    minutes: 1

claims:
  - id: a2-acrobot
    code: 9c699b3          # the five-seed wave's commit: only its clean runs count
    source: Supplement A.2, Figure 1(a)
    says: on Acrobot ours is the most sample-efficient of ours, disagreement (reward only) and disagreement_diff (the full method)
    env: acrobot
    metric: coverage
    statistic: auc
    best: ours
    over: [disagreement, disagreement_diff]
    context: [max, random]
    protocols:
      scale-free:            # every intrinsic reward divided by the running std of its discounted return
        overrides: [policy/reward_norm=return_std]
        series: [ours, disagreement, disagreement_diff, max]
    notes: |
      **Ten seeds of ours, disagreement and disagreement_diff, one commit (9c699b3).**
      Under the faithful protocol every seed of ours (0.902-0.920) is above every seed of disagreement
      (0.020-0.462) and of disagreement_diff (0.174-0.645), so no relabelling of the seeds is as
      extreme as the observed one: p = 1/184,756 = 5.41e-06 against each, and the verdict survives
      Holm's correction over the page. Seeds 5-9 were run because five a side give at best p = 1/252,
      which Holm's factor at 13 or more claims with a p no longer lets through. The margin is what the
      defaults make of the methods at `scale=small`: ours and max end with all 400 angle bins on every
      seed, while disagreement stalls on nine seeds of ten (final coverage 0.020-0.107, below random
      actions' 0.22-0.39). Its static ensemble's variance reward, in env units, is a median
      0.00016-0.00054 per imagined step on those seeds (0.023 on seed 0, the one that explores), far
      below SAC's fixed entropy weight (0.02); the generator's is 0.51-0.88 (`imagined_reward` in the
      exports).

      **Under the scale-free protocol the first comparison reverses.** With every intrinsic reward
      divided by the running standard deviation of its discounted return (`a2-acrobot@scale-free`),
      disagreement ends with 0.86-1.00 of the bins on every one of its ten seeds and ours with
      0.49-0.82 on its five: ours is behind disagreement (-0.169 [-0.252, -0.0898], p the other way
      0.000666 = 2/3,003) and level with disagreement_diff (+0.0472 [-0.0788, +0.167], p 0.287). So the
      claim is **not robust**: it holds with the rewards at their own scales and fails when the scales
      are taken out. The normalization is not neutral either: it sets every reward to one scale
      against the same entropy weight, and there ours and max explore less than at their own (mean
      area 0.564 and 0.663 against 0.913 and 0.877). A comparison that settles the question would tune
      the entropy weight (or learn it) for each method under both protocols; hx has not run it.
  - id: a2-acrobot-diff
    code: 9c699b3          # the five-seed wave's commit: only its clean runs count
    source: Supplement A.2, Figure 1(a)
    says: on Acrobot the full Disagreement method improves on its reward alone
    env: acrobot
    metric: coverage
    statistic: auc
    better: disagreement_diff
    than: disagreement
    context: [random]
    protocols:
      scale-free:            # every intrinsic reward divided by the running std of its discounted return
        overrides: [policy/reward_norm=return_std]
        series: [disagreement_diff, disagreement]
    notes: |
      **Ten seeds a side, one commit (9c699b3).**
      disagreement_diff is ahead of its reward alone: +0.271 [+0.151, +0.384], p 0.000325, and Holm's
      correction over the page lets it through (0.0039), which it did not at five seeds a side (p 6/252
      = 0.024). Every seed of disagreement_diff (0.174-0.645) is above every seed of disagreement but
      its seed 0 (0.462, the one seed where the reward alone explores; the others 0.020-0.105). What
      the full method gains here is that it does not stall where the reward alone does (a2-acrobot's
      note says why): disagreement_diff ends with 0.26-0.71 of the bins, around random actions'
      0.22-0.39: at this scale its gain is that it does not stall, not that it explores.

      **Under the scale-free protocol it is contradicted** (`a2-acrobot-diff@scale-free`: -0.216
      [-0.319, -0.111], ten seeds a side, p the other way 0.000617, Holm 0.00679): once the
      reward-only method's reward is taken off its scale it explores (final coverage 0.86-1.00), and
      seven of the full method's ten areas (0.269-0.617) are below every one of disagreement's
      (0.636-0.817). So the claim is **not robust**, and both of its verdicts survive Holm's
      correction: it holds at the rewards' own scales and is contradicted without them.
  - id: a2-antmaze
    code: 9c699b3          # the five-seed wave's commit: only its clean runs count
    source: Supplement A.2, Figure 1(b)
    says: on Ant Maze ours is the most sample-efficient of ours, disagreement and disagreement_diff
    env: antmaze
    metric: coverage
    statistic: auc
    best: ours
    over: [disagreement, disagreement_diff]
    context: [max, random]
    ablations:   # studies/fidelity2.yaml: each new default of the exploration agent switched off
      raw states: [policy.agent.normalize_states=false]
      no actor penalty: [policy.agent.policy_penalty=0.0]
      no gradient clipping: [policy.agent.grad_clip=null]
      newest transitions dropped: [policy.real_transitions=whole_rows]
      the authors' generator: [model=generator_authors]
    protocols:
      scale-free:            # every intrinsic reward divided by the running std of its discounted return
        overrides: [policy/reward_norm=return_std]
        series: [ours, disagreement, disagreement_diff, max]
    notes: |
      **The five-seed wave is under way** (`results/claims5/`, commit 9c699b3; this claim counts only
      its runs). What follows was measured on the three-seed wave (`results/claims/`, `results/fidelity2/`),
      which the table above no longer shows.

      **What was measured, and why the ordering is not (yet) resolved.** At `scale=small` (10k
      steps, the models and imagination at CPU sizes, docs/fidelity.md) MAX's maze has 7 cells and
      every model-based method ends at 6 or 7 of them, so the area under the curve differs only by
      pace, and the pace of one method spreads widely over seeds (ours reached its final count at
      steps 2500, 6500 and 1000). Over three seeds ours leads disagreement and disagreement_diff by
      Hedges' g +0.17 and +0.61, within one seed's spread. The likeliest reasons the supplement's
      margin does not show: the scale (a saturating maze at small sizes), three seeds, and the
      exploration agent's defaults, which decide the pace. **Ablation** (the table above;
      docs/results.md has the cells and steps): with all of the agent's earlier defaults at once
      (raw states, no actor penalty or gradient clipping, the newest transitions dropped) the
      generator was the slowest of the three on every seed (final count at steps 8000-10000) and max
      the fastest; with MAX's agent terms it is level with disagreement. The agent's state
      normalization, off on all three seeds, changed neither method's area measurably (mean area raw
      against normalized: ours 0.844 against 0.825, max 0.738 against 0.719, each within its seeds'
      spread). The other terms, each off on seed 0 only, moved the generator's area within the
      spread of its own seeds (0.759-0.916); max without the actor penalty scored above its best
      default seed (0.848 against 0.802), a one-seed hint that the penalty slows max in this maze.
      `disagreement_diff` (the claim's third method, areas 0.845, 0.779, 0.632; 7, 6 and 6 cells) is
      behind ours on average (0.752 against 0.825) and ahead of max: the four model-based methods of
      this maze are within one seed's spread of each other, all well above random actions (0.472).
  - id: a2-antmaze-diff
    code: 9c699b3          # the five-seed wave's commit: only its clean runs count
    source: Supplement A.2, Figure 1(b)
    says: on Ant Maze the full Disagreement method improves on its reward alone
    env: antmaze
    metric: coverage
    statistic: auc
    better: disagreement_diff
    than: disagreement
    protocols:
      scale-free:            # every intrinsic reward divided by the running std of its discounted return
        overrides: [policy/reward_norm=return_std]
        series: [disagreement_diff, disagreement]
    notes: |
      **The five-seed wave is under way** (`results/claims5/`, commit 9c699b3; this claim counts only
      its runs). What follows was measured on the three-seed wave (`results/claims/`, `results/fidelity2/`),
      which the table above no longer shows.

      **What was measured.** Three seeds each: the full method is behind its reward alone on average
      (areas 0.845, 0.779, 0.632 against 0.859, 0.873, 0.684), one cell short on two seeds (6 of 7),
      and their bootstrap interval included 0. The likeliest reasons: the saturating
      maze (a2-antmaze's note: every model-based method ends at 6 or 7 cells, so only the pace
      differs, and it spreads widely over seeds) and three seeds. The scale's uneven cut noted on
      the hand (the differentiable method keeps its full schedule, the reward-only one trains on a
      cut imagination) did not put the full method ahead in this maze.
  - id: a2-antmaze-reach
    code: 9c699b3          # the five-seed wave's commit: only its clean runs count
    source: Supplement A.2, Figure 1(b)
    says: on Ant Maze ours reaches 90 % of the maze (7 of 7 cells) in fewer steps than disagreement and disagreement_diff
    env: antmaze
    metric: coverage
    statistic: reach
    level: 0.9
    best: ours
    over: [disagreement, disagreement_diff]
    context: [max]
    protocols:
      scale-free:            # every intrinsic reward divided by the running std of its discounted return
        overrides: [policy/reward_norm=return_std]
        series: [ours, disagreement, disagreement_diff, max]
    notes: |
      **The five-seed wave is under way** (`results/claims5/`, commit 9c699b3; this claim counts only
      its runs). What follows was measured on the three-seed wave (`results/claims/`, `results/fidelity2/`),
      which the table above no longer shows.

      **What was measured.** The step at which a run first visits all 7 cells (a run that never does
      counts as 10000, a lower bound): ours 2500, 6500, never; disagreement 3250, 4000, 9000;
      disagreement_diff 4250, never, never; max 9750, 8250, never. Ours is first on one seed of
      three and the intervals span several thousand steps either way. The reasons are a2-antmaze's:
      a maze that every method nearly fills at `scale=small`, a pace that spreads over seeds by more
      than the gaps between methods, and three seeds.
  - id: a2-hand
    source: Supplement A.2, Figure 1(c)
    says: on HandManipulateBlock ours is the most sample-efficient of ours, disagreement and disagreement_diff
    env: hand_block
    metric: coverage
    statistic: auc
    best: ours
    over: [disagreement, disagreement_diff]
    context: [max, random]
    protocols:
      scale-free:            # every intrinsic reward divided by the running std of its discounted return
        overrides: [policy/reward_norm=return_std]
        series: [ours, disagreement, disagreement_diff, max]
    notes: |
      **What was measured.** Three seeds of each method at `scale=small` (10k steps, 33 episodes of
      300 steps, commit 63c0d1d). No method saturates: every model-based one ends at 29-34 % of the
      512 orientation bins and is still climbing (final coverage, mean over seeds: ours 0.313, max
      0.305, disagreement 0.294, disagreement_diff 0.337, random 0.247), so the area compares pace
      over the whole run. All four model-based methods beat random by a clear margin (area
      0.180-0.196 against 0.136), but their curves overlap within a seed's spread from the first
      thousand steps to the last (mean coverage at step 5000: ours 0.196, disagreement 0.200, max
      0.204, disagreement_diff 0.222). The supplement's ordering does not show: ours is level with
      disagreement (-0.00373 [-0.0387, +0.0239]) and, if anything, behind disagreement_diff (-0.0164
      [-0.0334, +0.000114]: the interval just reaches 0; p 0.15 the other way). **Likeliest reasons.**
      (1) Scale, and unevenly so: `scale=small` cuts the imagination that trains the exploration
      agent of ours, max and disagreement (32 actors, 25-step horizon, 4 episodes and about 120 SAC
      updates of batch 256 per refit, against the paper's 128 actors, 50 steps, 50 episodes and
      2,600 updates of batch 4096; docs/fidelity.md, "Departures of scale=small"), while
      disagreement_diff keeps its full schedule (100 actor steps on 256 real states per refit). The
      SAC-trained agents do learn (each is ahead of random actions), but on a 20-dimensional action
      space so short a training may leave too little room for their rewards to tell them apart,
      while it spares the one method that does not train that way. (2) Three seeds: the spread of
      one method over seeds (disagreement's final coverage 0.268-0.338) is as large as the gaps
      between methods. (3) No ledger row touches this env (its metric and episodes are the
      authors'), so the departures in play are the scale's. Not measured: the same runs with the
      paper's imagination schedule, which is GPU work (docs/claims_study.md has its cost).
  - id: a2-hand-diff
    source: Supplement A.2, Figure 1(c)
    says: on HandManipulateBlock the full Disagreement method improves on its reward alone
    env: hand_block
    metric: coverage
    statistic: auc
    better: disagreement_diff
    than: disagreement
    protocols:
      scale-free:            # every intrinsic reward divided by the running std of its discounted return
        overrides: [policy/reward_norm=return_std]
        series: [disagreement_diff, disagreement]
    notes: |
      **What was measured.** Three seeds each (a2-hand's runs). disagreement_diff is ahead of
      disagreement on average (area 0.196 against 0.184; final coverage 0.337 against 0.294) and in
      final coverage on seeds 0 and 2 (behind on seed 1), but the interval (+0.0126 [-0.0182,
      +0.0411]) includes 0. The likeliest reasons are a2-hand's: the seeds (disagreement's own
      spread, 0.268-0.338 at the end, is wider than the gap) and a scale that trims the SAC-trained
      method's imagination and not the differentiable method's schedule, which tilts this comparison
      towards the claim.
  - id: fig2b-antmaze-rnd
    code: 9c699b3          # the five-seed wave's commit: only its clean runs count
    source: Supplement A.3, Figure 2(b)
    says: in pure exploration of Ant Maze ours is more sample-efficient than RND
    env: antmaze
    metric: coverage
    statistic: auc
    better: ours
    than: rnd
    context: [random]
    notes: |
      Measured on the wave's runs (`results/claims5/fig2b/` and `fig2b_more/`, seeds 0-9 of ours and
      RND, 0-4 of random actions; commit 9c699b3, clean runs only; the three-seed runs of
      `results/claims/` and `results/fidelity2/` are set aside).

      **What the margin is made of.** RND visits 3-5 of the 7 cells (4.1 on average over ten seeds),
      as many as random actions (3-5, 3.8 on average over five), and its area (0.423-0.584) is that of
      random actions (0.416-0.595). Ours visits 6 or 7 cells on every one of its ten seeds (7 on six
      of them; area 0.648-0.945), so every seed of ours is above every seed of RND: the permutation
      test's p is the smallest a 10 vs 10 comparison allows, far below what Holm's correction over
      the page asks. RND has no dynamics model: SB3's SAC acts in the real env with the RND bonus as
      its reward, one update per step, and 10k steps of the ant are likely too few for a model-free
      agent to learn to walk, whatever its reward. The margin is wide, as the supplement's figure
      shows, but at this budget it compares a model-based explorer with one that has not yet left
      random behaviour, not two novelty signals.
  - id: fig2a-halfcheetah
    code: 9c699b3          # the five-seed wave's commit (groups fig2a, table2, transfer_*): only its clean runs count
    source: Supplement A.3, Figure 2(a)
    says: on HalfCheetah with the external reward, exploring with ours and then transferring gives a better task return than RND's bonus, PSNE and SAC
    env: halfcheetah
    metric: eval/return
    statistic: final_mean
    last: 5
    budget: 100k of 1M steps
    xlabel: environment steps (exploration included)
    series:
      ours: {method: ours, where: [experiment=transfer, transfer.warmup=true, sac@transfer.agent=sac_v1]}
      rnd_bonus: {method: rnd_bonus, where: [experiment=transfer]}
      psne: {method: psne, where: [experiment=transfer]}
      sac: {method: sac, where: [experiment=transfer, transfer.warmup=true, sac@transfer.agent=sac_v1]}
    best: ours
    over: [rnd_bonus, psne, sac]
    protocols:
      task-budget:           # ours trains as many task steps as the baselines (transfer.budget=task)
        overrides: [transfer.budget=task]
        series: [ours]
      raw-states:            # ours's agents read raw states, as every baseline's do
        overrides: [policy.agent.normalize_states=false]
        series: [ours]
    notes: |
      **Set aside: these are the earlier wave's numbers.** What follows describes the three-seed runs
      of `results/claims/fig2a/` and `results/claims/table2/` (commit 63c0d1d), which the page no
      longer scores: the claim counts only the wave's clean runs at 9c699b3 and reads "not measured"
      until they land. It stays as the record of what those runs showed, and will be rewritten from
      the wave's runs.

      **What was measured.** The mean of the last five evaluations (80k-100k steps), seeds 0, 1 and
      2: ours (10k steps of exploration, a 5k warm-up with its policy, then SAC v1 on the task)
      1994, 1902 and 1232; SAC (5k random steps, then SAC v1) 1192, 1236 and 4705; PSNE 4206, 4883
      and 1879; RND's bonus 3978, 3254 and 4244. Ours is behind PSNE and RND's bonus on every seed,
      the opposite of the supplement's figure for those two, and ahead of SAC on two seeds of three.
      Against RND's bonus every seed of ours is below every one of its seeds, which at three seeds a
      side is p = 0.05 the other way, not below it. The final policies' gaits, three episodes each
      (`hx-watch <run id> --episodes 3`; the run ids are in the exports), beside each run's last
      evaluation:

      | run | last evaluation | `upside_down` | `pitch_abs_mean` (rad) |
      |---|---|---|---|
      | ours, seeds 0 / 1 / 2 | 1987 / 2312 / 1321 | 0.00 / 0.00 / 0.99 | 0.85 / 1.05 / 2.87 |
      | sac, seeds 0 / 1 / 2 | 1226 / 1466 / 5180 | 0.95 / 0.66 / 0.00 | 2.79 / 2.00 / 0.09 |
      | psne, seeds 0 / 1 / 2 | 4457 / 5135 / 3029 | 0.00 / 0.00 / 0.76 | 0.07 / 0.09 / 2.27 |
      | rnd_bonus, seeds 0 / 1 / 2 | 4186 / 3697 / 4659 | 0.00 / 0.00 / 0.00 | 0.11 / 0.17 / 0.13 |

      Every run but PSNE's seed 2 falls in one of the gait bands of Table 2's notes (on its back,
      nose down, level); the level gait (3600-5200) is reached by every RND-bonus run, two PSNE runs
      and one SAC run, never by ours, which ends nose down or on its back. PSNE's seed 2 is
      unsteady: its last evaluation gave 3029, the three episodes above 770-2240, flipping partway
      through each. The likeliest reasons: (1) the learner (docs/fidelity.md, "PSNE's and RND's
      bonus's learner"): hx's PSNE and RND's bonus are SAC v1 with noise on the actor's weights or a
      bonus on the reward, where the supplement ran the authors' DDPG and PPO codes (and could not
      recover PSNE's published results), so they are likely stronger baselines here than in the
      supplement. (2) The budget: ours trains on the task reward from step 15k, the others from step
      5k, but that is not the gap: PSNE's seed 0 was at 4280 by step 85k. (3) Against SAC, the
      seeds: three, whose gaits split the runs into bands 1000-4000 apart, so the spread is wide.
  - id: table2-warmup-ours
    code: 9c699b3          # the five-seed wave's commit (groups fig2a, table2, transfer_*): only its clean runs count
    source: Supplement Table 2 (SAC v1 row)
    says: for ours, the warm-up with the exploration policy gives a better final return than transferring the weights alone
    env: halfcheetah
    metric: eval/return
    statistic: final_mean
    last: 5
    budget: 100k of 1M steps
    xlabel: environment steps (exploration included)
    series:
      ours (warm-up): {method: ours, where: [experiment=transfer, transfer.warmup=true, sac@transfer.agent=sac_v1]}
      ours: {method: ours, where: [experiment=transfer, transfer.warmup=false, sac@transfer.agent=sac_v1]}
    better: ours (warm-up)
    than: ours
    published: {ours (warm-up): 10999 +- 355, ours: 9701 +- 210}
    notes: |
      **Set aside: these are the earlier wave's numbers.** What follows describes the three-seed runs
      of `results/claims/fig2a/` and `results/claims/table2/` (commit 63c0d1d), which the page no
      longer scores: the claim counts only the wave's clean runs at 9c699b3 and reads "not measured"
      until they land. It stays as the record of what those runs showed, and will be rewritten from
      the wave's runs.

      **What was measured, and what decides it at this budget.** The mean of the last five
      evaluations, at 80k-100k steps of 100k in all (the paper's returns are after 1M: 10999 with
      the warm-up, 9701 without): with the warm-up 1994, 1902 and 1232 on seeds 0, 1 and 2; without
      it 1534, 1558 and 1673. Rolled out again (`hx-watch <run id> --episodes 3`, each run's id is
      in its export), the final policies differ in gait more than in pace: without the warm-up the
      cheetah runs on its back on all three seeds (`upside_down` 0.98-0.99 of the steps,
      `pitch_abs_mean` 2.9 rad); with it, on its feet and nose down on seeds 0 and 1 (`upside_down`
      0.00, `pitch_abs_mean` 0.8-1.1 rad) and on its back on seed 2 (`upside_down` 0.99, return
      1250-1340). So the margin is a count of flips: the warm-up kept two runs of three on their
      feet, and the third, on its back, scores below every run without the warm-up. The paper's 13 %
      gain after 1M steps need not be the same effect. Likeliest reasons a paper-scale run could
      differ: 1M steps where this runs 100k, a 10k warm-up where this takes 5k, and the seeds.
  - id: table2-warmup-sac
    code: 9c699b3          # the five-seed wave's commit (groups fig2a, table2, transfer_*): only its clean runs count
    source: Supplement Table 2 (SAC v1 row)
    says: for SAC, a warm-up of random steps gives a better final return than none
    env: halfcheetah
    metric: eval/return
    statistic: final_mean
    last: 5
    budget: 100k of 1M steps
    xlabel: environment steps
    series:
      sac (warm-up): {method: sac, where: [experiment=transfer, transfer.warmup=true, sac@transfer.agent=sac_v1]}
      sac: {method: sac, where: [experiment=transfer, transfer.warmup=false, sac@transfer.agent=sac_v1]}
    better: sac (warm-up)
    than: sac
    published: {sac (warm-up): 9363 +- 277, sac: 7273 +- 537}
    notes: |
      **Set aside: these are the earlier wave's numbers.** What follows describes the three-seed runs
      of `results/claims/fig2a/` and `results/claims/table2/` (commit 63c0d1d), which the page no
      longer scores: the claim counts only the wave's clean runs at 9c699b3 and reads "not measured"
      until they land. It stays as the record of what those runs showed, and will be rewritten from
      the wave's runs.

      **What was measured.** The mean of the last five evaluations of SAC v1 with 5k uniformly
      random steps before its first update: 1192, 1236 and 4705 on seeds 0, 1 and 2; without them:
      1974, 1105 and 1914. The mean goes the published way (9363 against 7273 after 1M steps) but
      the seeds disagree widely, and the gait explains each seed (`hx-watch <run id> --episodes
      3`): with the warm-up, on its back on seeds 0 and 1 (`upside_down` 0.93-0.98 and 0.46-0.85
      over three episodes) and level on seed 2 (`pitch_abs_mean` 0.09 rad, the best run of Table 2's
      cells); without it, on its feet nose down on seeds 0 and 2 (`pitch_abs_mean` 0.6-0.7 rad) and
      on its back on seed 1. At 100k steps a gait's band of return (in this study's last evaluations
      on the back about 1150-1700, nose down 2000-2500, level 3600-5200) is the whole of the
      difference, so the comparison counts gaits, and one level run of three decides the mean. The
      likeliest reasons the paper's result does not show: the budget (100k steps, whose 5k of
      warm-up are 5 % of them, not 1 %), and the seeds (three, as the paper's, against a spread this
      wide).
  - id: table2-ours-vs-sac
    code: 9c699b3          # the five-seed wave's commit (groups fig2a, table2, transfer_*): only its clean runs count
    source: Supplement Table 2 (SAC v1 row)
    says: with warm-up, ours gives a better final return than SAC
    env: halfcheetah
    metric: eval/return
    statistic: final_mean
    last: 5
    budget: 100k of 1M steps
    xlabel: environment steps
    series:
      ours (warm-up): {method: ours, where: [experiment=transfer, transfer.warmup=true, sac@transfer.agent=sac_v1]}
      sac (warm-up): {method: sac, where: [experiment=transfer, transfer.warmup=true, sac@transfer.agent=sac_v1]}
    better: ours (warm-up)
    than: sac (warm-up)
    published: {ours (warm-up): 10999 +- 355, sac (warm-up): 9363 +- 277}
    protocols:
      task-budget:           # ours trains as many task steps as the baselines (transfer.budget=task)
        overrides: [transfer.budget=task]
        series: [ours (warm-up)]
      raw-states:            # ours's agents read raw states, as every baseline's do
        overrides: [policy.agent.normalize_states=false]
        series: [ours (warm-up)]
    notes: |
      **Set aside: these are the earlier wave's numbers.** What follows describes the three-seed runs
      of `results/claims/fig2a/` and `results/claims/table2/` (commit 63c0d1d), which the page no
      longer scores: the claim counts only the wave's clean runs at 9c699b3 and reads "not measured"
      until they land. It stays as the record of what those runs showed, and will be rewritten from
      the wave's runs.

      **A comparison of gaits.** Ours with its warm-up scores 1994, 1902 and 1232 on seeds 0-2 (nose
      down, nose down, on its back); SAC with its random warm-up 1192, 1236 and 4705 (on its back,
      on its back, level). Ours is ahead on two seeds of three and far behind on the third, so the
      mean favours SAC (-669 on average). No ours run of Table 2 reached the level gait
      that one SAC run, two PSNE runs and every RND-bonus run did (fig2a-halfcheetah), which is
      where the next seeds, or a longer budget, would decide it. The reasons of table2-warmup-ours
      apply.
  - id: chain
    code: 9c699b3          # the five-seed wave's commit (ten seeds here): only its clean runs count
    source: Supplement, toy chain environment
    says: on the 40-state chain ours tries every transition in fewer episodes than max and disagreement
    env: chain
    metric: transitions_explored
    statistic: reach
    level: 1.0
    xlabel: episodes
    best: ours
    over: [max, disagreement]
    notes: |
      **Ten seeds a side, one commit (9c699b3).** Ours tries every transition in 5-7 episodes (mean
      5.6), max in 6-9 (7.2) and disagreement in 6-11 (7.4); of the C(20, 10) = 184,756 splits of
      twenty seeds into two tens, about 230 are as extreme as the split against max (p 0.00125) and 340
      as the one against disagreement (p 0.00182), and the claim survives Holm's correction over the page. The margin
      is one to two episodes of 49 steps, and ours is not first on every seed (seed 0: 7 episodes,
      max 6). The thirty runs repeat, step for step, the `transitions_explored` histories of the
      earlier ten-seed runs (`results/claims/chain/`, commit 63c0d1d with local edits, which is why
      those could give no verdict): the chain's runs depend only on the seed and the thread count.
