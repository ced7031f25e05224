"""Load benchmark (issue 16, not part of `make test`): one smoke multirun of N jobs, 4 at a time,
through hx-server (MLflow on PostgreSQL, artifacts served) and the same sweep straight into one
SQLite file; every run, metric step and artifact counted against what each job logged.

    python -m benchmarks.tracking_load [--jobs 100] [--n-jobs 4] [--episodes 10] [--write docs/tracking.md]
    python -m benchmarks.tracking_load --jobs 4 --n-jobs 4 --restart-after 0.3 [--fault postgresql] ...

What each job logged is its own ledger: the Hydra callback ``Ledger`` (added to the sweep with
``+hydra.callbacks.ledger``) wraps ``hx.store.tracking.Run.log_metrics`` and ``log_artifact`` in the job's
process and writes every (metric, step) and artifact name asked for to ``<job dir>/ledger.jsonl``
before the call. Results go to stdout as JSON and, with --write, into the marked section of
docs/tracking.md.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback

from hx.store.postgres import free_port

ROOT = Path(__file__).resolve().parent.parent
_ledger: dict[str, Path | None] = {"path": None}


def _record(entry: dict) -> None:
    if _ledger["path"] is not None:
        with open(_ledger["path"], "a") as handle:
            handle.write(json.dumps(entry) + "\n")


class Ledger(Callback):
    """Hydra callback: in each job's process, note every metric step and artifact the job logs."""

    def on_job_start(self, config: Any, **kwargs: Any) -> None:
        from hx.store import tracking

        path = Path(config.hydra.runtime.output_dir) / "ledger.jsonl"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"seed": int(config.seed)}) + "\n")
        _ledger["path"] = path
        if getattr(tracking.Run, "_ledger", False):  # a reused joblib worker: wrapped already
            return
        log_metrics, log_artifact = tracking.Run.log_metrics, tracking.Run.log_artifact

        def metrics(run, values: dict, step: int) -> None:
            _record({"metrics": sorted(values), "step": int(step)})
            log_metrics(run, values, step)

        def artifact(run, path, artifact_path=None) -> None:
            _record({"artifact": str(Path(artifact_path or "") / Path(path).name)})
            log_artifact(run, path, artifact_path)

        tracking.Run.log_metrics, tracking.Run.log_artifact, tracking.Run._ledger = metrics, artifact, True


def _start_server(data_dir: Path, port: int) -> tuple[subprocess.Popen, int]:
    """Start hx-server; its process and the port of the PostgreSQL it started."""
    proc = subprocess.Popen([sys.executable, "-m", "hx.store.server", "--data-dir", str(data_dir), "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines, pg_port = [], None
    for line in proc.stdout:
        lines.append(line)
        if line.startswith("[hx-server] PostgreSQL "):  # "... on 127.0.0.1:<port>", printed before the URI
            pg_port = int(line.rsplit(":", 1)[1])
        if "tracking.uri=" in line and pg_port is not None:
            return proc, pg_port
    raise RuntimeError(f"hx-server exited with {proc.wait()}:\n{''.join(lines)}")


def _sweep(uri: str, sweep_dir: Path, jobs: int, n_jobs: int, episodes: int, restart=None) -> float:
    """Run the sweep; ``restart`` = (s, callable): call it s seconds after a job's first metric step."""
    cmd = [str(Path(sys.executable).parent / "hx-run"), "-m", "env=chain", "method=random", "scale=smoke",
           f"seed=range({jobs})", "hydra/launcher=local", f"hydra.launcher.n_jobs={n_jobs}",
           f"experiment.episodes={episodes}", "experiment.stop_when_complete=false", f"tracking.uri={uri}",
           "tracking.startup_wait_s=300",  # jobs that start while the server restarts wait for it
           f"hydra.sweep.dir={sweep_dir}", "+hydra.callbacks.ledger._target_=benchmarks.tracking_load.Ledger"]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "OMP_NUM_THREADS": "1", "MLFLOW_TRACKING_URI": ""}
    start = time.time()
    with open(sweep_dir.parent / "sweep.log", "w") as log:
        proc = subprocess.Popen(cmd, cwd=sweep_dir.parent, env=env, stdout=log, stderr=subprocess.STDOUT)
        while restart and proc.poll() is None:  # restart[0] s after a job logged its first metric step
            if any('"metrics"' in p.read_text() for p in sweep_dir.glob("*/ledger.jsonl")):
                time.sleep(restart[0])
                restart[1]()
                break
            time.sleep(0.2)
        code = proc.wait()
    if code != 0:
        print(f"hx-run exited {code}:\n{(sweep_dir.parent / 'sweep.log').read_text()[-3000:]}", file=sys.stderr)
    return time.time() - start


def _count(uri: str, sweep_dir: Path) -> dict[str, Any]:
    from mlflow.tracking import MlflowClient

    client = MlflowClient(uri)
    runs = client.search_runs([client.get_experiment_by_name("hx").experiment_id], max_results=5000)
    parents = [r for r in runs if r.data.tags.get("hx.sweep") == "true"]
    children = {}
    for run in runs:
        if parents and run.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id:
            children.setdefault(run.data.tags["seed"], []).append(run)
    out = Counter(jobs=0, runs=len(runs), parents=len(parents), runs_under_parent=sum(map(len, children.values())),
                  finished=sum(r.info.status == "FINISHED" for r in runs), steps_logged=0, steps_found=0,
                  steps_missing=0, steps_doubled=0, artifacts_logged=0, artifacts_found=0, artifacts_missing=0)
    for ledger in sorted(sweep_dir.glob("*/ledger.jsonl")):
        lines = [json.loads(line) for line in ledger.read_text().splitlines()]
        out["jobs"] += 1
        want = Counter((k, e["step"]) for e in lines if "metrics" in e for k in e["metrics"])
        arts = {e["artifact"] for e in lines if "artifact" in e}
        match = children.get(str(lines[0]["seed"]), [])
        if len(match) != 1:
            out["steps_missing"] += len(want)
            out["artifacts_missing"] += len(arts)
            continue
        run_id = match[0].info.run_id
        got = Counter((k, m.step) for k in {k for k, _ in want} for m in client.get_metric_history(run_id, k))
        found = set(_walk(client, run_id, ""))
        out.update(steps_logged=len(want), steps_found=len(set(got) & set(want)),
                   steps_missing=len(set(want) - set(got)), steps_doubled=sum(n - 1 for n in got.values() if n > 1),
                   artifacts_logged=len(arts), artifacts_found=len(arts & found), artifacts_missing=len(arts - found))
    return dict(out)


def _walk(client, run_id: str, path: str) -> list[str]:
    names = []
    for entry in client.list_artifacts(run_id, path or None):
        names += _walk(client, run_id, entry.path) if entry.is_dir else [entry.path]
    return names


def _write(doc: Path, results: dict[str, Any], args: argparse.Namespace) -> None:
    """Replace the section between <!-- tracking_load:begin/end --> (tracking_fault with --restart-after,
    tracking_fault_postgresql with --fault postgresql)."""
    if not args.restart_after:
        tag, fault = "tracking_load", ""
    elif args.fault == "server":
        tag, fault = "tracking_fault", f" --restart-after {args.restart_after:g}"
    else:
        tag = "tracking_fault_postgresql"
        fault = f" --restart-after {args.restart_after:g} --fault postgresql --away {args.away:g}"
    begin, end = f"<!-- {tag}:begin -->", f"<!-- {tag}:end -->"
    keys = ["wall_s", "jobs", "runs_under_parent", "parents", "finished", "steps_logged", "steps_found",
            "steps_missing", "steps_doubled", "artifacts_logged", "artifacts_found", "artifacts_missing"]
    rows = ["| store | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    rows += [f"| {name} | " + " | ".join(str(r.get(k)) for k in keys) + " |" for name, r in results.items()]
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    text = (f"{begin}\nLast run: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {os.cpu_count()} cores "
            f"({platform.machine()}, load average {load} at the end), "
            f"`python -m benchmarks.tracking_load --jobs {args.jobs} --n-jobs {args.n_jobs} "
            f"--episodes {args.episodes}{fault}` (env=chain method=random scale=smoke, {args.n_jobs} at a time):\n\n"
            + "\n".join(rows)
            + f"\n{end}")
    old = doc.read_text()
    if begin in old:
        doc.write_text(old[: old.index(begin)] + text + old[old.index(end) + len(end) :])
    else:
        doc.write_text(old + "\n" + text + "\n")


def main(argv: list[str] | None = None) -> int:
    """Run both sweeps, count, print JSON, optionally write docs/tracking.md."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=100)
    parser.add_argument("--n-jobs", type=int, default=4)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--restart-after", type=float, default=0,
                        help="fault run: this many s after a job's first metric step, stop --fault and start it again")
    parser.add_argument(
        "--fault",
        choices=["server", "postgresql"],
        default="server",
        help="what the fault run restarts: hx-server (MLflow and its PostgreSQL) or only the "
        "PostgreSQL under a running MLflow server",
    )
    parser.add_argument(
        "--away", type=float, default=5.0, help="fault run with --fault postgresql: seconds it stays down"
    )
    parser.add_argument("--write", default=None, help="the markdown file whose marked section gets the table")
    args = parser.parse_args(argv)
    work = Path(tempfile.mkdtemp(prefix="hx-load-", dir="/tmp"))
    work.chmod(0o711)  # hx-server's PostgreSQL runs as an unprivileged user when we are root
    results: dict[str, Any] = {}
    port = free_port()
    server = dict(
        zip(("proc", "pg_port"), _start_server(work / "server", port), strict=True)
    )  # hx-server picks PostgreSQL's port

    def restart() -> None:
        if args.fault == "postgresql":
            from hx.store.postgres import Postgres

            pg = Postgres(work / "server", server["pg_port"])
            pg.stop()
            print(
                "[tracking_load] PostgreSQL stopped under the running server mid-sweep; "
                f"starting it in {args.away:g} s",
                flush=True,
            )
            time.sleep(args.away)
            pg.start()
            return
        server["proc"].terminate()
        server["proc"].wait(timeout=120)
        print("[tracking_load] hx-server stopped mid-sweep; starting it again", flush=True)
        server["proc"], server["pg_port"] = _start_server(work / "server", port)

    stores = [
        ("hx-server (PostgreSQL)", f"http://127.0.0.1:{port}"),
        ("SQLite file", f"sqlite:///{work / 'mlflow.db'}"),
    ]
    if args.restart_after:
        what = "hx-server restarted" if args.fault == "server" else "its PostgreSQL restarted"
        stores = [(f"hx-server (PostgreSQL), {what} mid-sweep", stores[0][1])]
    try:
        for name, store in stores:
            sweep_dir = work / name.split()[0] / "sweep"
            sweep_dir.parent.mkdir(parents=True, exist_ok=True)
            fault = (args.restart_after, restart) if args.restart_after else None
            wall = _sweep(store, sweep_dir, args.jobs, args.n_jobs, args.episodes, fault)
            results[name] = {"wall_s": round(wall, 1), **_count(store, sweep_dir)}
            print(json.dumps({name: results[name]}), flush=True)
    finally:
        server["proc"].terminate()
        server["proc"].wait(timeout=120)
        shutil.rmtree(work, ignore_errors=True)
    if args.write:
        _write(Path(args.write), results, args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
