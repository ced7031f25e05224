#!/usr/bin/env bash
# Runs one of the paper's sweeps: launchers/sweep.sh NAME [hydra overrides...], where NAME is a
# sweep preset in conf/paper/ (chain, table1, table2, ...: hx-run -m paper=NAME). One MLflow parent run with every job
# nested under it. Overrides, e.g.:
#   scale=small                     CPU-sized models and schedules
#   seed=0 method=ours              pin sweep parameters to run a slice
#   tracking.uri=http://127.0.0.1:5001   log elsewhere
set -euo pipefail
name="$1"; shift
cd "$(dirname "$0")/.."
exec "${HX_RUN:-.venv/bin/hx-run}" -m "paper=$name" "$@"
