# Parallel jobs on this machine through joblib (hydra-joblib-launcher, in hx[cluster]):
#   hx-run -m hydra/launcher=local hydra.launcher.n_jobs=4 ...
# Jobs share the SQLite store safely (hx.store.tracking locks it while a job opens it). Give each job
# fewer threads when they outnumber the cores, e.g. OMP_NUM_THREADS=1.
defaults:
  - joblib
n_jobs: 2
