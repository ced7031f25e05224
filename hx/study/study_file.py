"""The study file ``studies/<name>.yaml``: its jobs (a name and overrides each, :class:`JobSpec`), and
the sweeps that run its groups on a cluster (the file's format: :mod:`hx.study`)."""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

import yaml


@dataclass(frozen=True)
class JobSpec:
    """What a study file says of one of its jobs: the name it is exported under
    (``<group>/<env>-<method>-s<seed>``) and the hx-run overrides that make it. Not the job itself: the
    job, as Hydra launches it, is :class:`hx.run.job.Job`, which hx-run reads in the process the runner
    starts with these overrides."""

    name: str
    overrides: tuple[str, ...]


@dataclass
class Study:
    """A study: its name, the directory its exports go to, its jobs, and each group's guessed minutes."""

    name: str
    export: Path
    jobs: list[JobSpec]
    minutes: dict[str, float] = field(default_factory=dict)  # a group's guessed wall time per job

    def exported(self, job: JobSpec) -> Path:
        return self.export / f"{job.name}.json"

    def missing(self) -> list[JobSpec]:
        return [job for job in self.jobs if not self.exported(job).is_file()]


def override_value(v: object) -> str:
    """A grid value as Hydra's override grammar writes it (YAML's booleans as true / false)."""
    return str(v).lower() if isinstance(v, bool) else str(v)


def _job_name(group: str, values: dict[str, object]) -> str:
    head = [str(values[k]) for k in ("env", "method") if k in values]
    rest = [f"{k.split('.')[-1]}{override_value(values[k])}" for k in values if k not in ("env", "method", "seed")]
    tail = [f"s{values['seed']}"] if "seed" in values else []
    return f"{group}/{'-'.join(head + rest + tail)}"


def load_study(path: Path, root: Path | None = None) -> Study:
    """The study in ``path``; ``export`` is relative to ``root`` (default: the file's parent's parent)."""
    spec = yaml.safe_load(Path(path).read_text())
    for key in ("name", "export", "groups"):
        if key not in spec:
            raise ValueError(f"{path}: study key {key!r} is missing (expected name, export, groups)")
    root = Path(path).resolve().parent.parent if root is None else Path(root)
    common = [str(o) for o in spec.get("common", [])]
    jobs: list[JobSpec] = []
    minutes: dict[str, float] = {}
    for group in spec["groups"]:
        if "minutes" in group:
            if isinstance(group["minutes"], bool) or not isinstance(group["minutes"], int | float) \
                    or group["minutes"] <= 0:
                raise ValueError(f"{path}: group {group.get('name')!r}: minutes={group['minutes']!r} is not "
                                 "allowed: expected a positive number (the wall time of one job, in minutes)")
            minutes[group["name"]] = float(group["minutes"])
        grid = group.get("grid") or {}
        keys = list(grid)
        for combo in itertools.product(*(grid[k] for k in keys)):
            values = dict(zip(keys, combo, strict=True))
            overrides = ([f"{k}={override_value(v)}" for k, v in values.items()] + common
                         + [str(o) for o in group.get("overrides", [])])
            jobs.append(JobSpec(_job_name(group["name"], values), tuple(overrides)))
    names = [j.name for j in jobs]
    doubled = sorted({n for n in names if names.count(n) > 1})
    if doubled:
        raise ValueError(f"{path}: jobs named twice: {doubled}")
    return Study(spec["name"], root / spec["export"], jobs, minutes)


def group_commands(path: Path, scale: str | None = None, launcher: str | None = None) -> list[str]:
    """One ``hx-run -m`` per group of the study file (a Hydra sweep over its grid), for a cluster:
    ``scale`` replaces the study's ``scale=`` override, ``launcher`` adds ``hydra/launcher=...``."""
    spec = yaml.safe_load(Path(path).read_text())
    common = [str(o) for o in spec.get("common", [])]
    if scale is not None:
        common = [o for o in common if not o.startswith("scale=")] + [f"scale={scale}"]
    commands = []
    for group in spec["groups"]:
        grid = " ".join(f"{k}={','.join(override_value(v) for v in values)}"
                        for k, values in (group.get("grid") or {}).items())
        words = ["hx-run -m", *(f"hydra/launcher={launcher}",) * (launcher is not None), grid, *common,
                 *[str(o) for o in group.get("overrides", [])], f"++experiment.sweep={spec['name']}_{group['name']}"]
        commands.append(" ".join(w for w in words if w))
    return commands
