"""hx-migrate: copy a SQLite MLflow store's runs into a tracking server (hx-server).

``hx-migrate --from sqlite:///path/mlflow.db --to http://host:port [--experiment NAME ...]`` copies,
per experiment (created on the server by name if missing, its artifacts then served by the server):
every active run with its status, start and end times, tags, params, every metric with its whole
history (each value's step and timestamp), and its artifacts (downloaded from the source's artifact
store and uploaded through the server). Nested sweeps keep their shape: a child's ``mlflow.parentRunId``
tag is rewritten to the parent's new id. Each copy carries ``hx.migrated_from=<source uri>#<run id>``,
so running the command again copies only what is not there yet. Calls to the server go through
``hx.store.tracking.retry_locked``: a server restart mid-copy is waited out.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from hx.store.tracking import resolve_uri, retry_locked

PARENT = "mlflow.parentRunId"
MIGRATED = "hx.migrated_from"


def _all_runs(client, experiment_id: str) -> list:
    """Every active run of an experiment, across result pages."""
    runs, token = [], None
    while True:
        page = retry_locked(client.search_runs, [experiment_id], max_results=1000, page_token=token)
        runs.extend(page)
        token = page.token
        if not token:
            return runs


def _copy_artifacts(src, dst, run_id: str, new_id: str) -> int:
    """Upload every artifact of ``run_id`` (source) to ``new_id`` (server); returns the file count."""
    count = 0
    with tempfile.TemporaryDirectory(prefix="hx-migrate-") as tmp:
        for entry in src.list_artifacts(run_id):
            local = Path(src.download_artifacts(run_id, entry.path, tmp))
            parent = str(Path(entry.path).parent)
            if entry.is_dir:
                retry_locked(dst.log_artifacts, new_id, str(local), entry.path)
                count += sum(1 for p in local.rglob("*") if p.is_file())
            else:
                retry_locked(dst.log_artifact, new_id, str(local), None if parent == "." else parent)
                count += 1
    return count


def _copy_run(src, dst, run, experiment_id: str, source: str) -> tuple[str, int, int]:
    """Create the copy of ``run`` (without its parent link); returns (new id, metric values, files)."""
    from mlflow.entities import Metric, Param, RunTag

    tags = {k: v for k, v in run.data.tags.items() if k != PARENT}
    tags[MIGRATED] = f"{source}#{run.info.run_id}"
    new = retry_locked(dst.create_run, experiment_id, start_time=run.info.start_time, tags=tags,
                       run_name=run.info.run_name)
    new_id = new.info.run_id
    params = [Param(k, v) for k, v in sorted(run.data.params.items())]
    for i in range(0, len(params), 100):
        retry_locked(dst.log_batch, new_id, params=params[i : i + 100])
    values = []
    for key in sorted(run.data.metrics):
        values += [Metric(key, m.value, m.timestamp, m.step) for m in src.get_metric_history(run.info.run_id, key)]
    for i in range(0, len(values), 1000):
        retry_locked(dst.log_batch, new_id, metrics=values[i : i + 1000])
    extra = [RunTag(k, v) for k, v in tags.items() if k not in new.data.tags]
    for i in range(0, len(extra), 100):
        retry_locked(dst.log_batch, new_id, tags=extra[i : i + 100])
    files = _copy_artifacts(src, dst, run.info.run_id, new_id)
    if run.info.status != "RUNNING":
        retry_locked(dst.set_terminated, new_id, status=run.info.status, end_time=run.info.end_time)
    return new_id, len(values), files


def migrate(source: str, target: str, experiments: list[str] | None = None) -> dict[str, int]:
    """Copy the runs of ``source`` into ``target``; returns counts (runs, skipped, metric values, ...).

    Args:
        source: the store to read (``sqlite:///...``, or a bare path to a .db file).
        target: the tracking server (``http://host:port``).
        experiments: names to copy; None copies every active experiment.
    """
    from mlflow.tracking import MlflowClient

    if not target.startswith(("http://", "https://")):
        raise ValueError(f"--to {target!r}: expected a tracking server's http://host:port (hx-server prints it)")
    source = resolve_uri(source, Path.cwd())
    if source.startswith("sqlite:///") and not Path(source[len("sqlite:///"):]).is_file():
        raise ValueError(f"--from {source!r}: no such SQLite file")
    src, dst = MlflowClient(source), MlflowClient(target)
    wanted = list(src.search_experiments())
    if experiments:
        missing = set(experiments) - {e.name for e in wanted}
        if missing:
            raise ValueError(f"--experiment {sorted(missing)}: not in {source} (it has {[e.name for e in wanted]})")
        wanted = [e for e in wanted if e.name in experiments]
    counts = {"experiments": 0, "runs": 0, "skipped": 0, "metric_values": 0, "artifacts": 0, "parents": 0}
    for exp in wanted:
        _migrate_experiment(src, dst, exp, source, counts)
    return counts


def _migrate_experiment(src, dst, exp, source: str, counts: dict[str, int]) -> None:
    """Copy one experiment's runs not copied before (adding to ``counts``), then link the copied
    children to their parents' new ids."""
    found = retry_locked(dst.get_experiment_by_name, exp.name)
    exp_id = found.experiment_id if found else retry_locked(dst.create_experiment, exp.name, tags=exp.tags)
    counts["experiments"] += 1
    copied = {r.data.tags[MIGRATED].rsplit("#", 1)[1]: r.info.run_id
              for r in _all_runs(dst, exp_id) if r.data.tags.get(MIGRATED, "").startswith(f"{source}#")}
    runs = _all_runs(src, exp.experiment_id)
    fresh: set[str] = set()
    for run in runs:
        if run.info.run_id in copied:
            counts["skipped"] += 1
            continue
        new_id, values, files = _copy_run(src, dst, run, exp_id, source)
        copied[run.info.run_id], fresh = new_id, fresh | {run.info.run_id}
        counts["runs"] += 1
        counts["metric_values"] += values
        counts["artifacts"] += files
    for run in runs:  # every copy exists now: link children to their parents' new ids
        parent = run.data.tags.get(PARENT)
        if run.info.run_id in fresh and parent:
            if parent not in copied:
                raise RuntimeError(f"run {run.info.run_id}: its parent {parent} ({PARENT}) is not in "
                                   f"experiment {exp.name!r} of {source}")
            retry_locked(dst.set_tag, copied[run.info.run_id], PARENT, copied[parent])
            counts["parents"] += 1


def main(argv: list[str] | None = None) -> int:
    """Console script ``hx-migrate``."""
    parser = argparse.ArgumentParser(prog="hx-migrate", description=__doc__.split("\n\n")[0])
    parser.add_argument("--from", dest="source", required=True, help="sqlite:///path/mlflow.db (or the path)")
    parser.add_argument("--to", dest="target", required=True, help="http://host:port of the tracking server")
    parser.add_argument("--experiment", action="append", help="copy only this experiment (repeatable)")
    args = parser.parse_args(argv)
    try:
        counts = migrate(args.source, args.target, args.experiment)
    except (ValueError, RuntimeError) as err:
        print(f"[hx-migrate] {err}", file=sys.stderr)
        return 1
    print("[hx-migrate] " + ", ".join(f"{k}={v}" for k, v in counts.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
