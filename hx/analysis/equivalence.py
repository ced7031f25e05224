"""One version of the code per claim: which commits a claim's runs came from, and the equivalence
records that declare two commits behaviour-identical for some methods.

A record is one JSON file under ``<exports>/equivalence/`` (``results/equivalence/*.json``)::

    {"format": 1, "commits": ["<40-hex a>", "<40-hex b>"], "cases": ["acrobot/ours", ...],
     "identical": true, "differences": [], "command": "...", "made": "<ISO date>"}

The command that compares two commits and writes such a file is ``python -m hx.run.equivalence``; this module
only reads them. The rule (:func:`code_version`): the runs a claim compares must come from one clean
commit, or, for every method m of them, from commits that the records with ``identical: true`` whose
``cases`` include ``"<env>/<m>"`` join into one class (the union of their commit pairs). A dirty tree
(a commit ending in ``-dirty``) or a run with no commit recorded never joins anything.
"""
from __future__ import annotations

import json
import re
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

from hx.analysis.export import RECORDS, ExportedRun

FORMAT = 1
DIRECTORY = RECORDS  # under an exports directory: records, not runs
DIRTY = "-dirty"
HEX40 = re.compile(r"[0-9a-f]{40}")
CASE = re.compile(r"[^/\s]+/[^/\s]+")


@dataclass(frozen=True)
class Record:
    """One equivalence record (module docstring); ``path`` is the file it was read from."""

    path: Path
    commits: tuple[str, ...]
    cases: frozenset[str]
    identical: bool
    differences: tuple[str, ...]
    command: str
    made: str


def _bad(path: Path, key: str, value: Any, expected: str) -> ValueError:
    return ValueError(f"equivalence record {path}: {key}={value!r} is not allowed: expected {expected}")


def _list_of(path: Path, data: dict, key: str, pattern: re.Pattern, what: str, least: int) -> tuple[str, ...]:
    value = data[key]
    if not (isinstance(value, list) and len(value) >= least
            and all(isinstance(v, str) and pattern.fullmatch(v) for v in value)):
        raise _bad(path, key, value, f"a list of at least {least} {what}")
    return tuple(value)


def _checked(path: Path, data: dict) -> Record:
    """The record's values, each of the type and form the module docstring gives."""
    if data["format"] != FORMAT:
        raise _bad(path, "format", data["format"], f"{FORMAT}")
    commits = _list_of(path, data, "commits", HEX40, "distinct full commit hashes (40 lowercase hex digits)", 2)
    if len(set(commits)) != len(commits):
        raise _bad(path, "commits", data["commits"], "distinct commits")
    cases = _list_of(path, data, "cases", CASE, "'<env>/<method>' names", 1)
    if not isinstance(data["identical"], bool):
        raise _bad(path, "identical", data["identical"], "true or false")
    differences = data["differences"]
    if not isinstance(differences, list) or not all(isinstance(d, str) for d in differences):
        raise _bad(path, "differences", differences, "a list of strings")
    if data["identical"] and differences:
        raise _bad(path, "differences", differences, "an empty list when identical is true")
    for key in ("command", "made"):
        if not isinstance(data[key], str) or not data[key].strip():
            raise _bad(path, key, data[key], "a non-empty string")
    try:
        datetime.fromisoformat(data["made"])
    except ValueError:
        raise _bad(path, "made", data["made"], "an ISO 8601 date, e.g. 2027-01-05 or 2027-01-05T10:00:00") from None
    return Record(Path(path), commits, frozenset(cases), data["identical"], tuple(differences), data["command"],
                  data["made"])


def read_record(path: Path) -> Record:
    """One record, checked: a JSON object with every key of the module docstring, each well formed."""
    try:
        data = json.loads(Path(path).read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"equivalence record {path}: not JSON ({e})") from None
    if not isinstance(data, dict):
        raise _bad(path, "the file", data, "a JSON object")
    keys = ("format", "commits", "cases", "identical", "differences", "command", "made")
    missing = [k for k in keys if k not in data]
    if missing:
        raise ValueError(f"equivalence record {path}: key(s) {missing} missing; a record has {list(keys)}")
    return _checked(path, data)


def load_records(exports: list[Path]) -> list[Record]:
    """Every record under ``<directory>/equivalence/`` of each exports directory, by path."""
    return [read_record(p) for d in exports for p in sorted((Path(d) / DIRECTORY).glob("*.json"))]


class _Classes:
    """Union-find over commit hashes."""

    def __init__(self) -> None:
        self.parent: dict[str, str] = {}

    def find(self, x: str) -> str:
        self.parent.setdefault(x, x)
        while self.parent[x] != x:
            self.parent[x] = self.parent[self.parent[x]]
            x = self.parent[x]
        return x

    def join(self, x: str, y: str) -> None:
        self.parent[self.find(x)] = self.find(y)


def commits_of(run: ExportedRun) -> list[str]:
    """The commits a run's code came from: its ``git_commit``, and those of the processes it was
    resumed in (``hx.resumed_commits``, comma- or space-separated); "" where none is recorded."""
    first = run.identity.get("git_commit", "")
    resumed = re.split(r"[,\s]+", run.identity.get("hx.resumed_commits", "").strip())
    return list(dict.fromkeys([first, *(c for c in resumed if c)]))


@dataclass(frozen=True)
class CodeVersion:
    """Whether a claim's runs come from one version of the code: ``one``; ``reason`` when not; the
    records it relied on when it took more than one commit."""

    one: bool
    commits: tuple[str, ...]
    reason: str = ""
    records: tuple[Path, ...] = ()


def short(commit: str) -> str:
    """A commit as the page writes it: 7 hex digits, ``-dirty`` kept; ``unrecorded`` for none."""
    if not commit:
        return "unrecorded"
    return commit[:7] + (DIRTY if commit.endswith(DIRTY) else "")


def commit_words(runs: list[ExportedRun]) -> str:
    """The commits of ``runs`` as the page and the figures write them: ``63c0d1d, 63c0d1d-dirty``."""
    return ", ".join(sorted({short(c) for r in runs for c in commits_of(r)})) or "no runs"


def _apart(env: str, methods: list[str], commits: tuple[str, ...],
           records: list[Record]) -> tuple[list[str], set[Path]]:
    """The cases ``<env>/<method>`` whose records leave ``commits`` in more than one class, and the
    records that join any of them."""
    used: set[Path] = set()
    apart = []
    for method in methods:
        classes = _Classes()
        applied = [r for r in records if r.identical and f"{env}/{method}" in r.cases]
        for record in applied:
            for other in record.commits[1:]:
                classes.join(record.commits[0], other)
        roots = {classes.find(c) for c in commits}
        if len(roots) > 1:
            apart.append(f"{env}/{method}")
        used |= {r.path for r in applied if classes.find(r.commits[0]) in roots}
    return apart, used


def code_version(env: str, runs: dict[str, list[ExportedRun]], records: list[Record]) -> CodeVersion:
    """The rule of the module docstring for the runs a claim compares, ``runs[method]``."""
    per_commit: dict[str, int] = {}
    for run in (r for group in runs.values() for r in group):
        for commit in commits_of(run):
            per_commit[commit] = per_commit.get(commit, 0) + 1
    commits = tuple(sorted(per_commit))
    counted = ", ".join(f"{short(c)} ({per_commit[c]} run{'s' if per_commit[c] > 1 else ''})" for c in commits)
    unknown = [c for c in commits if not HEX40.fullmatch(c)]
    if unknown:
        return CodeVersion(False, commits, f"runs from {counted}; {' and '.join(short(c) for c in unknown)} "
                           f"{'is' if len(unknown) == 1 else 'are'} no known version of the code (a dirty tree, "
                           "or no commit recorded)")
    if len(commits) <= 1:
        return CodeVersion(True, commits)
    apart, used = _apart(env, sorted(m for m, group in runs.items() if group), commits, records)
    if apart:
        return CodeVersion(False, commits, f"runs from {counted}; no equivalence record declares them "
                           f"behaviour-identical for {', '.join(apart)}")
    return CodeVersion(True, commits, records=tuple(sorted(used)))
