# hx: one run = env x model x reward x policy, driven by an experiment, logged to MLflow.
#   hx-run env=chain method=ours seed=3 scale=smoke        (one run)
#   hx-run -m env=chain method=ours,max,disagreement,random seed=0,1,2   (a sweep: one parent run)
# Order matters: the env picks its family and default policy, then the method preset picks
# model + reward (and a policy where the method fixes one), then the scale preset, then the command line.
defaults:
  - family: discrete   # chosen by the env: discrete | continuous (methods read it)
  - model: ensemble
  - reward: variance
  - policy: mcts
  - task_agent: sac     # how experiment=transfer's task agent learns: sac | psne | rnd_bonus (methods pick)
  - sac: exp            # SAC hyper-parameters of SAC-based policies (Table 1's rows); methods pick
  - experiment: explore   # before env and method: env=halfcheetah and method=sac pick transfer
  - env: chain
  - method: disagreement   # the fastest model-based method on a CPU; method=ours is the paper's
  - scale: paper
  # Family-specific sizes of the scale preset (model sizes, fit schedule, steps): chosen, not picked.
  - optional scale_family: ${scale}_${family}
  - paper: null         # one of the paper's sweeps (conf/paper/): hx-run -m paper=table1; after env and method, so its loop wins
  - override hydra/job_logging: hx   # hx's lines on the console and in <output dir>/<job>.log
  - _self_

seed: 0
# With -m: list each job, its env steps and where it would log, and run nothing.
dry_run: false
# A rerun into an output directory (hydra.run.dir / hydra.sweep.dir) whose run finished reports that
# run and runs nothing; rerun=true starts a new MLflow run there. Unfinished runs always resume.
rerun: false
# auto: CUDA when available, else CPU. Or cpu, cuda, cuda:1.
device: auto
# torch's threads on the CPU for this job (null: torch's own default, one per core). 1: a sweep's jobs
# and a study's parallel runs do not fight over the cores, and the small networks here gain little from
# more. The thread count is part of what makes a run reproducible: the same seed, thread count, device
# and package versions give the same numbers (docs/reliability.md); it is recorded as runtime.torch_threads.
threads: 1

# Resume after a kill: rerun the same command with the same output directory (hydra.run.dir=...;
# a sweep's jobs keep theirs). A checkpoint is written at the first episode end after every
# `every` env steps (0: only when SIGTERM or SIGUSR1 arrives); the newest `keep` files stay.
checkpoint:
  every: 2000
  keep: 2
  # After a Ctrl-C, the seconds a run waits for its next episode end to save there; past that it
  # stops without saving and the rerun continues from its last checkpoint (null: wait however long).
  stop_wait_s: 10

tracking:
  # null: sqlite:///<absolute launch directory>/mlflow.db, unless MLFLOW_TRACKING_URI is set.
  uri: null
  experiment: hx
  # null: <directory of the sqlite file>/mlartifacts for sqlite stores; the server's default otherwise.
  artifact_root: null
  # How long a job keeps retrying a store that is away (an http server restarting, its database
  # down, a locked SQLite file) before it fails with its checkpoint kept (docs/tracking.md).
  retry_timeout_s: 300
  # How long the start-up check waits for an http(s) server that does not answer before it refuses
  # tracking.uri: short, so that a mistyped port fails in seconds. A sweep whose jobs may start while
  # its server restarts (a cluster) asks for longer: tracking.startup_wait_s=300.
  startup_wait_s: 5

hydra:
  job:
    chdir: false
    name: cli             # the job's log is <output dir>/cli.log (Hydra would name it after hx/cli/main.py)
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    mlflow_sweep:
      _target_: hx.run.sweep_parent.SweepParentRun
