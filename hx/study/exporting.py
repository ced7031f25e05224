"""A study job's run exported into ``<export>/<job>.json`` (hx.analysis.export): from the study's
work directory as each job finishes, or from a cluster's store, where the job's sweep ran."""
from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from hx.analysis.export import PATH_OVERRIDES, export_run
from hx.study.ledger import run_seconds
from hx.study.state import store_uri
from hx.study.study_file import JobSpec, Study


def export_job(study: Study, job: JobSpec, work: Path) -> Path:
    """Export the job's run from the work directory's store, with its versions and the seconds it ran."""
    from mlflow.tracking import MlflowClient

    files = work / job.name / "hx"
    run_id = (files / "mlflow_run_id").read_text().strip()
    versions = json.loads((files / "versions.json").read_text()) if (files / "versions.json").is_file() else None
    client = MlflowClient(tracking_uri=store_uri(work))
    path = study.exported(job)
    export_run(client, run_id, path, job=job.name, overrides=list(job.overrides), versions=versions,
               run_s=run_seconds(job, work))
    return path


def reexport(study: Study, work: Path) -> list[JobSpec]:
    """Rewrite the exports of the exported jobs whose run directories are in ``work``; those jobs."""
    done = [j for j in study.jobs if study.exported(j).is_file() and (work / j.name / "hx" / "mlflow_run_id").is_file()]
    for job in done:
        export_job(study, job, work)
    return done


def export_from_store(study: Study, uri: str, experiment: str = "hx") -> list[Path]:
    """Export the study's missing jobs from runs of a store (a cluster's sweeps): a FINISHED run is a
    job's when its overrides, less those that only say where its files, store and compute went
    (hx.analysis.export.PATH_OVERRIDES), are exactly the job's - a run with one setting more (a fair
    protocol's ``policy/reward_norm=return_std``) is another job's; the newest such run is taken."""
    from mlflow.tracking import MlflowClient

    from hx.analysis.store import find_runs

    client = MlflowClient(tracking_uri=uri)
    runs = list(reversed(find_runs(client, experiment, status="FINISHED")))  # newest first
    written = []
    for job in study.missing():
        for run in runs:
            if _defining(run.data.tags.get("overrides", "").split()) == _defining(job.overrides):
                export_run(client, run.info.run_id, study.exported(job), job=job.name, overrides=list(job.overrides))
                written.append(study.exported(job))
                break
    return written


def _defining(overrides: Sequence[str]) -> set[str]:
    """The overrides that make a job what it is: all but where it wrote and ran."""
    return {o for o in overrides if not o.lstrip("+").startswith(PATH_OVERRIDES)}
