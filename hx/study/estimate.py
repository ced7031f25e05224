"""How long a study's missing jobs will take, from the times of its exported jobs alike."""
from __future__ import annotations

from pathlib import Path

from hx.analysis.export import read_export
from hx.study.state import progress, running_elsewhere
from hx.study.study_file import JobSpec, Study


def _setting(job: JobSpec) -> tuple[str, tuple[str, ...]]:
    """A job's group and its overrides but the seed: jobs alike in cost."""
    return job.name.split("/")[0], tuple(o for o in job.overrides if not o.startswith("seed="))


def time_left(study: Study, jobs: int = 2, work: Path | None = None) -> str:
    """How long the study's missing jobs will take, ``jobs`` at a time: each job costs the median time
    (``run_s``, else ``wall_s``) of exported jobs with the same group and overrides but the seed (or,
    without one, of the same group), else its group's ``minutes`` from the study file; jobs with
    neither are counted, not guessed. With ``work``, a job running there counts for the share of its
    last progress bar still to go."""
    walls: dict[tuple, list[float]] = {}
    for job in study.jobs:
        path = study.exported(job)
        if path.is_file() and (cost := read_export(path).seconds) is not None:
            walls.setdefault(_setting(job), []).append(cost)
            walls.setdefault(_setting(job)[:1], []).append(cost)
    seconds, guessed, unknown = 0.0, set[str](), dict[str, int]()
    for job in study.missing():
        group = _setting(job)[0]
        known = walls.get(_setting(job)) or walls.get((group,))
        bar = progress(work / f"{job.name}.log") if work is not None and running_elsewhere(job, work) else None
        share = 1 - bar[1] / bar[2] if bar and bar[2] else 1.0
        if known:
            seconds += share * sorted(known)[len(known) // 2]
        elif group in study.minutes:
            seconds += share * 60 * study.minutes[group]
            guessed.add(group)
        else:
            unknown[group] = unknown.get(group, 0) + 1
    if not study.missing():
        return "nothing left to run"
    words = [f"about {seconds / jobs / 3600:.1f} h of running left, {jobs} at a time, from the times of "
             "exported jobs alike (upper bounds where the machine was shared)"]
    if guessed:
        words.append("for " + ", ".join(f"{g} ({study.minutes[g]:g} min a job)" for g in sorted(guessed))
                     + " the study file's guess, until one of its jobs is exported")
    if unknown:
        words.append("not counted: " + ", ".join(f"{n} jobs of {g} (none exported, no minutes given)"
                                                 for g, n in unknown.items()))
    return "; ".join(words)
