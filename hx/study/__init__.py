"""Studies: a study is a file ``studies/<name>.yaml``, a named list of hx-run jobs whose results are
exported into the repository as they finish (docs/claims_study.md).

A study file lists groups of jobs; each group is a grid of overrides (every combination is one job)
plus overrides common to the group and to the study:

    name: fidelity2
    export: results/fidelity2          # relative to the study file's repository root
    common: [scale=small]
    groups:
      - name: antmaze
        grid: {env: [antmaze], method: [ours, max, disagreement], seed: [0, 1, 2]}
      - name: antmaze_raw_states
        grid: {env: [antmaze], method: [ours, max], seed: [0, 1, 2]}
        overrides: [policy.agent.normalize_states=false]
        minutes: 15                    # optional: a job's wall time, a guess until one is exported

``python -m hx.study run studies/fidelity2.yaml --work DIR`` runs the jobs that have no export yet,
``--jobs`` at a time (each with ``OMP_NUM_THREADS=1``), each in ``DIR/<job>`` with the store
``DIR/mlflow.db``; a job stopped mid-way resumes from its checkpoint when the same command runs again
on the same machine. Each finished job is exported to ``<export>/<job>.json`` (hx.analysis.export),
which is what survives a new machine. ``--code COMMIT`` runs the jobs with the code of that commit (a
git worktree under ``DIR/code``), so that the checkout can be edited while a long study runs. Before
its first job starts, ``run`` asks a job's interpreter which hx it imports and refuses (exit 2) when
that code is not a commit's (:mod:`hx.core.code_version`). ``status`` says where each job stands and
how long the rest will take. On a cluster, ``commands --scale paper --launcher slurm`` prints one
``hx-run -m`` sweep per group, and ``export --uri <the cluster's store>`` writes the exports of the
jobs it finished.

    study_file.py  the study file: its jobs' names and overrides (``JobSpec``), one sweep per group
    snapshot.py    the code the jobs import: this interpreter's hx, or a git worktree of a commit
    ledger.py      a job's files in the work directory, and the seconds its processes ran
    state.py       where a job stands on this machine (running, stopped at step N, ...); its log
    processes.py   a job's process, and the signals that stop a runner and are passed on to its jobs
    runner.py      the missing jobs, so many at a time, each exported as it finishes
    exporting.py   a job's run into ``<export>/<job>.json``, from the work directory or a cluster's store
    estimate.py    the time the missing jobs will take
    cli.py         ``python -m hx.study run|status|commands|export|reexport``
"""
