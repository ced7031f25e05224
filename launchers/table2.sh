#!/usr/bin/env bash
# Table 2: {ours, SAC} x {warm-up, none} x the task agent's SAC set {sac_v1, exp}; 3 seeds (24 runs).
# Usage: launchers/table2.sh [hydra overrides...]  (see launchers/sweep.sh)
exec "$(dirname "$0")/sweep.sh" table2 "$@"
