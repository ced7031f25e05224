#!/usr/bin/env bash
# Table 1: ours, MAX, Disagreement, ICM, SAC with their Table 1 SAC settings, transferred to HalfCheetah with and without warm-up; 3 seeds (30 runs).
# Usage: launchers/table1.sh [hydra overrides...]  (see launchers/sweep.sh)
exec "$(dirname "$0")/sweep.sh" table1 "$@"
