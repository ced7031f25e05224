#!/usr/bin/env bash
# A.2: ours, Disagreement, Disagreement with the differentiable reward on acrobot, antmaze, hand_block; 3 seeds (27 runs).
# Usage: launchers/extended_disagreement.sh [hydra overrides...]  (see launchers/sweep.sh)
exec "$(dirname "$0")/sweep.sh" extended_disagreement "$@"
