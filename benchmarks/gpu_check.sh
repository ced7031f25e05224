#!/usr/bin/env bash
# The paper-scale figures on a CUDA machine (docs/claims_study.md, "At paper scale"):
#   benchmarks/gpu_check.sh [OUT]        # OUT: where the results go (default ./gpu-check)
# 1. the benchmark suite (`make bench`: every figure against its floor) on the device;
# 2. `hx-run env=antmaze method=ours scale=paper` for a window of WINDOW_S seconds (default 180),
#    and the hours of that paper-scale run projected from it (benchmarks/projection.py);
# 3. with ALL=1, every other distinct run of the claims study the same way (39 runs: about
#    2 x WINDOW_S each, so give it an hour or more).
# Refuses to start where torch sees no CUDA device. Each step's output goes to OUT as text and JSON.
set -euo pipefail
out=${1:-gpu-check}; window=${WINDOW_S:-180}
cd "$(dirname "$0")/.."
py=${PYTHON:-.venv/bin/python}
mkdir -p "$out"
"$py" -c "import torch, sys; sys.exit(0 if torch.cuda.is_available() else 'no CUDA device: this script measures the GPU path')"
"$py" -c "import torch; print(torch.__version__, torch.version.cuda, torch.cuda.get_device_name(0))" | tee "$out/device.txt"
echo "[gpu-check] the benchmark suite on cuda ..." >&2
"$py" -m benchmarks.run --device cuda --out "$out/bench_cuda.json" | tee "$out/bench_cuda.txt"
echo "[gpu-check] env=antmaze method=ours scale=paper: a window of ${window} s ..." >&2
"$py" -m benchmarks.projection --device cuda --only "env=antmaze method=ours" --seconds "$window" \
  --out "$out/projection_antmaze_ours.json" | tee "$out/projection_antmaze_ours.txt"
if [ "${ALL:-0}" = 1 ]; then
  "$py" -m benchmarks.projection --device cuda --seconds "$window" --out "$out/projection_all.json" \
    | tee "$out/projection_all.txt"
fi
echo "[gpu-check] results in $out/ (device.txt, bench_cuda.*, projection_*.txt and .json)" >&2
