"""The adapter to Stable-Baselines3: everything of hx that speaks SB3's language.

hx never reimplements SAC; its policies, task agents, experiments and entry points reach SB3
through these modules (``tests/test_layers.py`` checks that no other package of hx but the task
agents, which are SAC subclasses, imports ``stable_baselines3``):

- ``sac_agent``: SB3's SAC built from the paper's hyper-parameter sets (``SACSettings``,
  ``make_sac``), saved, loaded, and given real transitions;
- ``explore_sac``, ``actor_penalty``, ``batched_critic``: the exploration agent as MAX trains it
  (states normalized, the actor penalty, clipped gradients), its twin critics as one batched module;
- ``sac_state``: an agent's checkpoint state as plain tensors;
- ``imagination_env``: a VecEnv of imagined rollouts in sampled dynamics models;
  ``reward_wrapper``: the real env rewarded by an intrinsic reward;
- ``logger``: SB3's logger writing into hx's metric sink (``hx.core.sinks.MetricSink``);
- callbacks, one concern each, as SB3's ``common/callbacks.py``: ``checkpoint_callback``
  (checkpoints inside ``learn``), ``eval_callback`` (evaluations of the deterministic policy),
  ``progress_callback`` (a progress bar), ``logger.DumpWhenDue`` (the logger's dumps);
- ``warm_start``: a task agent started from an exploration policy.

None of them knows the experiment that uses it, nor the run, the store or the CLI.
"""
