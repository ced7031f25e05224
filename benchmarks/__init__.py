"""hx's benchmark suite (issue 7): every figure a ratio against a reference measured in the same run.

``python -m benchmarks.run`` (``make bench``) measures, in one process, and writes
``benchmarks/results.json`` plus a printed table; ``--quick`` runs a tiny version in seconds.

Modules, one benchmark each:

- :mod:`benchmarks.ensemble_step`: a paper-scale static-ensemble training step vs the GEMM floor;
- :mod:`benchmarks.generator_step`: a generator sample + amortized-SVGD step vs the ensemble step;
- :mod:`benchmarks.mcts_step`: one chain action (MCTS) and a whole 30-episode chain run;
- :mod:`benchmarks.imagination`: imagined transitions per second of the model-backed VecEnv;
- :mod:`benchmarks.sac_wrapper`: SB3 SAC steps per second behind hx's reward wrapper vs plain;
- :mod:`benchmarks.scaling`: generator step and variance reward vs ensemble and batch size;
- :mod:`benchmarks.startup`: hx-run's refusals and a smoke run's first progress line vs ``python -c pass``.

Shared pieces: :mod:`benchmarks.timing` (repeated, interleaved timing and its statistics),
:mod:`benchmarks.gemm` (the FLOPs and measured matmul rate of an ensemble MLP),
:mod:`benchmarks.builders` (hx's own objects, built from the real config tree),
:mod:`benchmarks.machine` (what the numbers were measured on), :mod:`benchmarks.table` (printing).
"""
