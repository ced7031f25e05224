#!/usr/bin/env bash
# A whole run's wall time at two commits (docs/benchmarks.md):
#   benchmarks/side_by_side.sh [--together] OLD NEW "env=acrobot method=ours" SEED...
# Each commit runs from a git worktree of it (its hx first on PYTHONPATH, this checkout's .venv), with one
# torch thread, scale=small, into its own store under $HX_BENCH_DIR (default /tmp/hx-side-by-side);
# one line per run goes to $HX_BENCH_DIR/side_by_side.txt. By default the two commits alternate, one
# run at a time: run it on an idle machine. With --together the two runs of a seed start at once, one
# per core, so that whatever else the machine does falls on both alike (a machine with 2 free cores).
set -uo pipefail
together=false
if [ "${1:-}" = "--together" ]; then together=true; shift; fi
old=$1 new=$2 case=$3; shift 3
repo=$(cd "$(dirname "$0")/.." && pwd); base=${HX_BENCH_DIR:-/tmp/hx-side-by-side}
mkdir -p "$base"
for c in "$old" "$new"; do
  [ -d "$base/tree-$c" ] || git -C "$repo" worktree add --detach "$base/tree-$c" "$c" >/dev/null
done
tag=$(echo "$case" | tr ' =' '_-')

one_run() {  # one_run SEED COMMIT: the run, then its line
  local seed=$1 c=$2 dir start end rc
  dir="$base/runs/$tag-s$seed-$c"; rm -rf "$dir"; mkdir -p "$dir"
  start=$(date +%s.%N)
  # shellcheck disable=SC2086  # $case is several overrides
  (cd "$dir" && OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 MLFLOW_TRACKING_URI= PYTHONPATH="$base/tree-$c" \
     "$repo/.venv/bin/python" -m hx.cli $case scale=small seed="$seed" hydra.run.dir="$dir/run" \
     tracking.uri="sqlite:///$dir/mlflow.db" > "$dir/log.txt" 2>&1)
  rc=$?
  end=$(date +%s.%N)
  printf "%s seed=%s commit=%s rc=%s wall_s=%.1f load=%s together=%s\n" "$tag" "$seed" "$c" "$rc" \
    "$(echo "$end - $start" | bc)" "$(cut -d' ' -f1 /proc/loadavg)" "$together" | tee -a "$base/side_by_side.txt"
}

for seed in "$@"; do
  if $together; then
    one_run "$seed" "$old" & one_run "$seed" "$new" & wait
  else
    for c in "$old" "$new"; do one_run "$seed" "$c"; done
  fi
done
