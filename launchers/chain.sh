#!/usr/bin/env bash
# The supplement's chain comparison: ours, MAX, Disagreement, random; 5 seeds (20 runs).
# Usage: launchers/chain.sh [hydra overrides...]  (see launchers/sweep.sh)
exec "$(dirname "$0")/sweep.sh" chain "$@"
