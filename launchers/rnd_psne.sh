#!/usr/bin/env bash
# A.3: HalfCheetah with external reward for ours, RND, PSNE, SAC (12 runs), then pure exploration on
# Ant Maze for ours vs RND (6 runs): two sweeps, two MLflow parent runs.
# Usage: launchers/rnd_psne.sh [hydra overrides...]  (see launchers/sweep.sh)
"$(dirname "$0")/sweep.sh" rnd_psne "$@"
exec "$(dirname "$0")/sweep.sh" rnd_psne_antmaze "$@"
