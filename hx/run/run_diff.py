"""Two runs of one case (an env and a method at the same scale and seed) under two commits, compared
on everything they logged but what differs by construction.

Compared, exactly: every metric history (each ``(step, value)`` point, SB3's training metrics
included; values as the store holds them, NaN equal to NaN), every param, and every tag. Not
compared: run ids, start and end times, metric timestamps, and the tags, params and overrides named
in :data:`EXCLUDED_TAGS`, :data:`EXCLUDED_PARAMS` and :data:`LOCATION_OVERRIDES`, each with the
reason it differs between two runs of the same code.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

#: Tags that differ between two runs of identical code by construction.
EXCLUDED_TAGS = {
    "git_commit": "the commit under test: the two sides differ in it by design",
    "mlflow.source.git.commit": "the same commit, in MLflow's own tag",
    "hx.output_dir": "the run's directory: each side runs in a folder of its own",
}
#: Params likewise.
EXCLUDED_PARAMS = {
    "tracking.uri": "the store: each side logs to its own",
}
#: Overrides (words of the ``overrides`` tag) that say where a run wrote, not what it ran: the tag is
#: compared with these left out. Hydra's own directories are listed in case a command passes them
#: as overrides (hx-run keeps hydra.* out of the tag).
LOCATION_OVERRIDES = ("tracking.uri=", "hydra.run.dir=", "hydra.sweep.dir=", "hydra.sweep.subdir=")


@dataclass(frozen=True)
class LoggedRun:
    """What one run logged: ``metrics[key]`` is its history as ``(step, value)`` pairs, in step order."""

    params: dict[str, str]
    tags: dict[str, str]
    metrics: dict[str, list[tuple[int, float]]]


def read_logged(client, run_id: str) -> LoggedRun:
    """A run of the store behind ``client`` (an ``MlflowClient``), every metric's whole history."""
    run = client.get_run(run_id)
    metrics = {key: sorted((int(m.step), float(m.value)) for m in client.get_metric_history(run_id, key))
               for key in sorted(run.data.metrics)}
    return LoggedRun(dict(run.data.params), dict(run.data.tags), metrics)


def _same(x: float, y: float) -> bool:
    return x == y or (math.isnan(x) and math.isnan(y))


def _overrides(tag: str) -> str:
    return " ".join(w for w in tag.split() if not w.startswith(LOCATION_OVERRIDES))


def _history(case: str, key: str, a: list[tuple[int, float]], b: list[tuple[int, float]]) -> str | None:
    """The first point where two histories part, and how many more do; None when they are equal."""
    apart = [i for i, (p, q) in enumerate(zip(a, b, strict=False)) if p[0] != q[0] or not _same(p[1], q[1])]
    if not apart and len(a) == len(b):
        return None
    if apart:
        i = apart[0]
        (sa, va), (sb, vb) = a[i], b[i]
        said = (f"{case}: metric {key} step {sa}: {va!r} vs {vb!r}" if sa == sb
                else f"{case}: metric {key} point {i}: {va!r} at step {sa} vs {vb!r} at step {sb}")
        more = len(apart) - 1
        tail = [f"{more} more points differ"] if more else []
    else:
        said, tail = f"{case}: metric {key}: equal over the first {min(len(a), len(b))} points", []
    if len(a) != len(b):
        tail.append(f"{len(a)} points vs {len(b)}")
    return said + (f" ({'; '.join(tail)})" if tail else "")


def _values(case: str, what: str, a: dict[str, str], b: dict[str, str], excluded) -> list[str]:
    absent = "(absent)"
    return [f"{case}: {what} {key}: {a.get(key, absent)} vs {b.get(key, absent)}"
            for key in sorted(set(a) | set(b)) if key not in excluded and a.get(key) != b.get(key)]


def differences(case: str, a: LoggedRun, b: LoggedRun, sides: tuple[str, str]) -> list[str]:
    """Every difference between ``a`` and ``b`` (the runs of ``case`` under the commits ``sides`` name,
    e.g. their 7-digit prefixes) on what the module docstring lists, one line each."""
    found = []
    for key in sorted(set(a.metrics) | set(b.metrics)):
        if key not in b.metrics or key not in a.metrics:
            found.append(f"{case}: metric {key}: only under {sides[0] if key in a.metrics else sides[1]}")
        elif (said := _history(case, key, a.metrics[key], b.metrics[key])) is not None:
            found.append(said)
    found += _values(case, "param", a.params, b.params, EXCLUDED_PARAMS)
    tags_a, tags_b = dict(a.tags), dict(b.tags)
    for tags in (tags_a, tags_b):
        if "overrides" in tags:
            tags["overrides"] = _overrides(tags["overrides"])
    found += _values(case, "tag", tags_a, tags_b, EXCLUDED_TAGS)
    return found


def compared(run: LoggedRun) -> str:
    """What a comparison of ``run`` covers, in words: ``5 metrics (82 points), 117 params, 26 tags``."""
    points = sum(len(h) for h in run.metrics.values())
    params = len(set(run.params) - set(EXCLUDED_PARAMS))
    tags = len(set(run.tags) - set(EXCLUDED_TAGS))
    return f"{len(run.metrics)} metrics ({points} points), {params} params, {tags} tags"
