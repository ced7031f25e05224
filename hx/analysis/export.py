"""A finished run as a small JSON file, so that results outlive the machine and its MLflow store.

One file per run: its identity (the job's name in a study, the overrides, method, env, seed, scale,
git commit, package versions, MLflow run id) and the full history of every metric it logged except
SB3's training diagnostics (``sac/*``), as ``[step, value]`` pairs. :func:`load_exports` reads a
directory of them back; the study runner (hx.study) writes one as each job finishes and
skips the jobs whose file exists.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hx.analysis.store import find_runs

FORMAT = 1
SKIPPED_PREFIXES = ("sac/",)  # SB3's losses: large, and not results
IDENTITY_TAGS = ("method", "env", "model", "reward", "policy", "task_agent", "experiment", "seed", "scale",
                 "git_commit", "hx.resumed_commits", "overrides", "mlflow.runName")


@dataclass
class ExportedRun:
    """One exported run (see the module docstring); ``metrics[key]`` is a list of ``(step, value)``."""

    job: str
    overrides: list[str]
    identity: dict[str, str]
    metrics: dict[str, list[tuple[int, float]]]
    run_id: str = ""
    wall_s: float | None = None  # from the run's opening to its end: a resumed run's stops included
    extra: dict[str, Any] = field(default_factory=dict)
    run_s: float | None = None  # the seconds its processes ran, over every resume (a study runner's count)

    @property
    def seconds(self) -> float | None:
        """What the run cost: ``run_s`` where it was counted, else ``wall_s``."""
        return self.run_s if self.run_s is not None else self.wall_s

    @property
    def method(self) -> str:
        return self.identity.get("method", "")

    @property
    def seed(self) -> int:
        return int(self.identity.get("seed", 0))

    def curve(self, key: str) -> tuple[list[int], list[float]]:
        """(steps, values) of one metric, in step order; KeyError naming what there is when absent."""
        if key not in self.metrics:
            raise KeyError(f"run {self.job} has no metric {key!r}; it has {sorted(self.metrics)}")
        points = sorted(self.metrics[key])
        return [int(s) for s, _ in points], [float(v) for _, v in points]

    def final(self, key: str) -> float:
        """The last logged value of a metric."""
        return self.curve(key)[1][-1]


def read_run(client, run, *, job: str | None = None, overrides: list[str] | None = None,
             metrics: bool = True) -> ExportedRun:
    """An MLflow run (a ``Run`` of the store behind ``client``) as an :class:`ExportedRun`, in memory:
    its identity from its tags, its overrides (``overrides``, else its ``overrides`` tag), and with
    ``metrics`` every metric history but SB3's losses."""
    tags = run.data.tags
    histories = {}
    for key in sorted(run.data.metrics) if metrics else ():
        if not key.startswith(SKIPPED_PREFIXES):
            history = client.get_metric_history(run.info.run_id, key)
            histories[key] = sorted((int(m.step), float(m.value)) for m in history)
    wall = None
    if run.info.end_time and run.info.start_time:
        wall = (run.info.end_time - run.info.start_time) / 1000.0
    runtime = {k: v for k, v in run.data.params.items() if k.startswith("runtime.")}
    return ExportedRun(job=job if job is not None else run.info.run_name,
                       overrides=list(overrides) if overrides is not None else tags.get("overrides", "").split(),
                       identity={k: tags[k] for k in IDENTITY_TAGS if k in tags}, metrics=histories,
                       run_id=run.info.run_id, wall_s=wall, extra={"status": run.info.status, "runtime": runtime})


def export_run(client, run_id: str, path: Path, *, job: str, overrides: list[str],
               versions: dict[str, str] | None = None, run_s: float | None = None) -> ExportedRun:
    """Read run ``run_id`` from the store behind ``client`` (an ``MlflowClient``) and write it to ``path``;
    ``versions``: the package versions the run recorded (its ``hx/versions.json``), when at hand;
    ``run_s``: the seconds its processes ran, where the caller counted them."""
    exported = read_run(client, client.get_run(run_id), job=job, overrides=overrides)
    exported.extra["versions"] = dict(versions or {})
    exported.run_s = run_s
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "job": job, "overrides": exported.overrides, "identity": exported.identity,
               "run_id": run_id, "wall_s": exported.wall_s, "run_s": run_s, "extra": exported.extra,
               "metrics": {k: [[s, v] for s, v in pts] for k, pts in exported.metrics.items()}}
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(payload, indent=0, sort_keys=True) + "\n")
    tmp.replace(path)  # a file that exists is complete
    return exported


def read_export(path: Path) -> ExportedRun:
    """One exported file back."""
    data = json.loads(Path(path).read_text())
    if data.get("format") != FORMAT:
        raise ValueError(f"{path}: export format {data.get('format')!r}, this hx reads format {FORMAT}")
    return ExportedRun(job=data["job"], overrides=list(data["overrides"]), identity=dict(data["identity"]),
                       metrics={k: [(int(s), float(v)) for s, v in pts] for k, pts in data["metrics"].items()},
                       run_id=data.get("run_id", ""), wall_s=data.get("wall_s"), extra=data.get("extra", {}),
                       run_s=data.get("run_s"))


RECORDS = "equivalence"  # a folder of an exports directory that holds equivalence records, not runs


def load_exports(directory: Path) -> list[ExportedRun]:
    """Every exported run under ``directory`` (recursively), ordered by job name; the equivalence
    records of its ``equivalence/`` folder (hx.analysis.equivalence) are not runs and are left out."""
    directory = Path(directory)
    return [read_export(p) for p in sorted(directory.rglob("*.json"))
            if p.relative_to(directory).parts[0] != RECORDS]


# Overrides that say where a run's files, store and compute went, not what it measured.
PATH_OVERRIDES = ("hydra.", "hydra/", "tracking.", "checkpoint.", "device=", "++experiment.sweep=", "experiment.sweep=",
                  "rerun=")  # rerun=true: a new run of the same experiment (hx-run), not another experiment
IDENTITY_OVERRIDES = ("env=", "method=", "seed=", "scale=")


def setting_overrides(run: ExportedRun) -> set[str]:
    """The run's overrides that change what it measures beyond its env, method, seed and scale."""
    return {o for o in run.overrides if not o.startswith(PATH_OVERRIDES + IDENTITY_OVERRIDES)}


def identity_key(run: ExportedRun) -> tuple:
    """What makes two runs the same experiment: env, method, seed, scale and every other override
    except where its files and store went."""
    overrides = tuple(sorted(o for o in run.overrides if not o.startswith(PATH_OVERRIDES)))
    ident = run.identity
    return ident.get("env"), ident.get("method"), ident.get("seed"), ident.get("scale"), overrides


def dedupe(runs: list[ExportedRun]) -> tuple[list[ExportedRun], list[ExportedRun]]:
    """``(kept, dropped)``: one run per :func:`identity_key` (the first one given), so that a rerun
    never counts twice."""
    kept: dict[tuple, ExportedRun] = {}
    dropped = []
    for run in runs:
        key = identity_key(run)
        if key in kept:
            dropped.append(run)
        else:
            kept[key] = run
    return list(kept.values()), dropped


def unique_runs(runs: list) -> tuple[list, list]:
    """``(kept, dropped)``: one run per (method, env, seed, scale and every other override but where its
    files and store went), the rule of exported runs (:func:`identity_key`, ``PATH_OVERRIDES``) applied
    to the store's runs, so that a rerun never counts twice. Of a group the newest FINISHED run is
    kept (else the newest); ``kept`` keeps the order given. A run without an ``overrides`` tag (not
    logged by hx-run) cannot be told apart and is always kept."""
    known = [r for r in runs if "overrides" in r.data.tags]
    preferred = sorted(known, key=lambda r: (r.info.status != "FINISHED", -(r.info.start_time or 0)))
    kept_ids = {e.run_id for e in dedupe([read_run(None, r, metrics=False) for r in preferred])[0]}
    keep = ["overrides" not in r.data.tags or r.info.run_id in kept_ids for r in runs]
    return [r for r, k in zip(runs, keep, strict=True) if k], [r for r, k in zip(runs, keep, strict=True) if not k]


def from_store(client, experiment: str = "hx") -> list[ExportedRun]:
    """Every FINISHED job run of ``experiment`` in the store behind ``client``, as :class:`ExportedRun`
    objects (read in memory, nothing written), newest first."""
    return [read_run(client, run) for run in reversed(find_runs(client, experiment, status="FINISHED"))
            if "method" in run.data.tags]
