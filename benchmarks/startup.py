"""Start-up (issue 34): seconds from a command's exec to what its user first sees, beside a bare
``python -c pass`` measured in the same process tree.

Four commands, each a subprocess of this one, timed in interleaved rounds (bare, refusal, class
refusal, run; then again) so that all four see about the same load:

- ``bare``: ``python -c pass``, the interpreter alone;
- ``refusal``: ``hx-run env=chain method=ours scale=smoke seed=abc``, refused on a plain value, to
  its exit (status 2);
- ``class_refusal``: ``hx-run env=chain method=icm scale=smoke``, which only the option classes
  refuse (policy=mcts cannot score reward=icm), to its exit (status 2);
- ``first_progress``: ``hx-run env=chain method=ours scale=smoke``, to its first progress line (the
  ``explore`` bar on stderr), into a temporary MLflow store; the run is then killed. An untimed
  warm-up round creates that store, so every timed run opens an existing one, as every run but a
  store's first does (MLflow's creation of a store, its schema migrations, costs 4-8 s more). The
  suite's ``--quick`` has no warm-up round: its one round's run opens a copy of an empty store
  (:mod:`benchmarks.empty_store`).

Each ``*_vs_bare`` is the median of the per-round ratios. Beside each wall time, ``*_cpu_s`` is the
CPU time (user and system) the command used, which other jobs on the machine hardly change where
they stretch its wall time. ``hx-run`` is run as ``python -m hx.cli``.

    python -m benchmarks.startup [--rounds N] [--code DIR]

``--code DIR`` times the hx of another checkout (its root goes first on the commands' PYTHONPATH),
e.g. ``git worktree add /tmp/base <commit>`` for a before-and-after figure with one venv.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.empty_store import copy_empty_store
from benchmarks.machine import load_average
from benchmarks.timing import stats

CHAIN = ["env=chain", "scale=smoke"]
REFUSAL = [*CHAIN, "method=ours", "seed=abc"]
CLASS_REFUSAL = [*CHAIN, "method=icm"]
RUN = [*CHAIN, "method=ours"]
REFUSED = {"refusal": "seed='abc' is not allowed", "class_refusal": "reward='icm' is not allowed"}
PROGRESS = b"explore:"  # the explore loop's tqdm bar: its first write is the first progress line
ROUNDS, QUICK_ROUNDS = 5, 1
TIMEOUT_S = 300.0


def _env(code: Path | None) -> dict[str, str]:
    env = {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1"}
    env.pop("TQDM_DISABLE", None)  # the progress line is what is waited for
    if code is not None:
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(code), env.get("PYTHONPATH", "")) if p)
    return env


def children_cpu_s() -> float:
    """CPU seconds (user and system) of this process's children that have ended so far."""
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    return used.ru_utime + used.ru_stime


def time_exit(args: list[str], cwd: Path, env: dict[str, str], expect: str | None = None) -> tuple[float, float]:
    """(wall, CPU) seconds from exec to exit of ``args``; a refusal (``expect``: a part of its message)
    must exit with status 2 and say it, anything else with 0."""
    cpu, start = children_cpu_s(), time.perf_counter()
    proc = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=TIMEOUT_S)
    wall = time.perf_counter() - start
    wanted = 0 if expect is None else 2
    if proc.returncode != wanted or (expect is not None and expect not in proc.stderr):
        raise RuntimeError(f"{' '.join(args)} exited {proc.returncode} (expected {wanted}"
                           f"{f' saying {expect!r}' if expect else ''}):\n{proc.stderr[-3000:]}")
    return wall, children_cpu_s() - cpu


def time_first_progress(args: list[str], cwd: Path, env: dict[str, str]) -> tuple[float, float]:
    """(wall, CPU) seconds from exec of ``args`` to the first write of its progress bar on stderr
    (the CPU time: until it is killed, at once after that write)."""
    cpu, start = children_cpu_s(), time.perf_counter()
    proc = subprocess.Popen(args, cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    assert proc.stderr is not None
    seen = b""
    try:
        while PROGRESS not in seen:
            chunk = os.read(proc.stderr.fileno(), 65536)
            if not chunk or time.perf_counter() - start > TIMEOUT_S:
                proc.kill()
                raise RuntimeError(f"{' '.join(args)} printed no progress line (exit {proc.wait()}):\n"
                                   f"{seen.decode(errors='replace')[-3000:]}")
            seen += chunk
        wall = time.perf_counter() - start
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        proc.stderr.close()
    return wall, children_cpu_s() - cpu


def measure(rounds: int, code: Path | None = None, *, warm_up: bool = True) -> dict:
    """The four timings over ``rounds`` interleaved rounds, after one untimed warm-up round that creates
    the store (``warm_up=False``: none, the runs open a copy of an empty store)."""
    env = _env(code)
    hx_run = [sys.executable, "-m", "hx.cli"]
    names = ("bare", "refusal", "class_refusal", "first_progress")
    samples: dict[str, list[float]] = {name: [] for name in names}
    cpu: dict[str, list[float]] = {name: [] for name in names}
    with tempfile.TemporaryDirectory(prefix="hx-startup-") as folder:
        tmp = Path(folder)
        store = f"tracking.uri=sqlite:///{tmp / 'mlflow.db'}"
        untimed = 1 if warm_up else 0
        if not warm_up:
            copy_empty_store(tmp / "mlflow.db")
        for i in range(untimed + rounds):
            run_dir = f"hydra.run.dir={tmp / f'run-{i}'}"
            timed = {
                "bare": time_exit([sys.executable, "-c", "pass"], tmp, env),
                "refusal": time_exit([*hx_run, *REFUSAL, store, run_dir], tmp, env, REFUSED["refusal"]),
                "class_refusal": time_exit([*hx_run, *CLASS_REFUSAL, store, run_dir], tmp, env,
                                           REFUSED["class_refusal"]),
                "first_progress": time_first_progress([*hx_run, *RUN, store, run_dir], tmp, env),
            }
            if i >= untimed:  # a warm-up round warms the file cache and creates the store
                for name, (wall, used) in timed.items():
                    samples[name].append(wall)
                    cpu[name].append(used)
    out: dict = {f"{name}_s": stats(values, "s") for name, values in samples.items()}
    out.update({f"{name}_cpu_s": stats(values, "s") for name, values in cpu.items()})
    for name in ("refusal", "class_refusal", "first_progress"):
        ratios = [t / b for t, b in zip(samples[name], samples["bare"], strict=True)]
        out[f"{name}_vs_bare"] = stats(ratios, "x")
    out["commands"] = {"refusal": "hx-run " + " ".join(REFUSAL), "class_refusal": "hx-run " + " ".join(CLASS_REFUSAL),
                       "first_progress": "hx-run " + " ".join(RUN)}
    return out


def run(*, quick: bool, device=None) -> dict:
    """The benchmark suite's entry (benchmarks.run): the start-up figures of this checkout's hx."""
    del device  # start-up runs on the CPU, device=auto, as a user's first command does
    return measure(QUICK_ROUNDS, warm_up=False) if quick else measure(ROUNDS)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.startup", description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=ROUNDS, help=f"timed rounds (default {ROUNDS})")
    parser.add_argument("--code", type=Path, default=None, help="the root of another checkout whose hx is timed")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error(f"--rounds={args.rounds}: expected at least 1")
    before = load_average()
    result = measure(args.rounds, args.code.resolve() if args.code else None)
    result["code"] = str(args.code.resolve()) if args.code else str(Path(__file__).resolve().parents[1])
    result["load_average"] = {"start": before, "end": load_average()}
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
