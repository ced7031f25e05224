"""What tells one method's runs apart beside their seed: the settings a report groups them by, so that
two settings are never counted as two seeds of one.

A run's *settings* are the overrides it was started with (its ``overrides`` tag) except where its files,
store and compute went (hx.analysis.export.PATH_OVERRIDES), its env and method (the rows and panels
of every report), and its seed and the run it reused (``experiment.explore_run_id``: one per seed),
plus its scale (tag ``scale``). Each setting is compared by its resolved value (the run's params: a
run that left ``reward.space`` at its default equals one that typed the default), else as typed.

:func:`split` groups runs by every setting whose value differs among them - an ablation
``reward.space=next_state,output`` gives two groups, each labelled by ``reward.space`` - or by the
keys a user names (``--by KEY``); :func:`pooled` says which differing settings a ``--by`` leaves
pooled, so that a report can say it.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hx.analysis.export import PATH_OVERRIDES

SCOPE = ("env", "method")  # what every report already keeps apart (rows, panels)
SEED_BOUND = ("seed", "experiment.explore_run_id")  # differ from seed to seed by design
UNSET = "(unset)"


class UnknownSetting(ValueError):
    """A setting key that cannot group runs (env, method, seed) or that no run has."""


def _key(word: str) -> tuple[str, str]:
    """``(key, value)`` of one override as typed: ``+a.b=1`` -> ("a.b", "1"), ``~a`` -> ("a", "(deleted)")."""
    if word.startswith("~"):
        return word[1:].split("=", 1)[0], "(deleted)"
    key, _, value = word.lstrip("+").partition("=")
    return key, value


def typed(run) -> dict[str, str]:
    """The run's setting overrides as typed, key -> value (module docstring)."""
    words = run.data.tags.get("overrides", "").split()
    out = {}
    for word in words:
        if word.lstrip("+").startswith(PATH_OVERRIDES):
            continue
        key, value = _key(word)
        if key not in SCOPE + SEED_BOUND and key != "scale":
            out[key] = value
    return out


def value(run, key: str, as_typed: str | None = None) -> str:
    """The run's value of setting ``key``: its resolved param (``key``, or ``<key>.name`` for a group
    choice; ``group@package`` reads the package), else its tag, else ``as_typed``, else "(unset)"."""
    name = key.split("@", 1)[1] if "@" in key else key
    params = run.data.params
    for candidate in (name, f"{name}.name"):
        if candidate in params:
            return params[candidate]
    tag = run.data.tags.get(name)
    if tag is not None:
        return tag
    return as_typed if as_typed is not None else UNSET


def _keys(runs: Sequence) -> list[str]:
    found = {k for run in runs for k in typed(run)}
    return [*sorted(found), "scale"]


def differing(runs: Sequence) -> list[str]:
    """The settings whose value differs among ``runs`` (in key order; ``scale`` last)."""
    typed_values = [typed(run) for run in runs]
    keys = _keys(runs)
    return [k for k in keys if len({value(r, k, t.get(k)) for r, t in zip(runs, typed_values, strict=True)}) > 1]


@dataclass(frozen=True)
class Setting:
    """One group's values of the settings that tell it from the other groups of its method."""

    values: tuple[tuple[str, str], ...] = ()  # (key, value), in the keys' order

    @property
    def label(self) -> str:
        """``reward.space=next_state`` (several: space-separated); "" when the method has one setting."""
        return " ".join(f"{k}={v}" for k, v in self.values)

    def as_dict(self) -> dict[str, str]:
        return dict(self.values)


def split(runs: Sequence, setting_keys: Sequence[str] | None = None) -> dict[Setting, list]:
    """The runs (of one method on one env) by setting: by every setting that differs among them, or
    by the keys ``setting_keys`` (read with :func:`value`: an override, a param or a tag). Groups in
    order of their values; runs in the order given."""
    keys = list(setting_keys) if setting_keys is not None else differing(runs)
    groups: dict[Setting, list] = {}
    for run in runs:
        given = typed(run)
        setting = Setting(tuple((k, value(run, k, given.get(k))) for k in keys))
        groups.setdefault(setting, []).append(run)
    return {s: groups[s] for s in sorted(groups, key=lambda s: tuple(v for _, v in s.values))}


def pooled(runs: Sequence, setting_keys: Sequence[str]) -> dict[str, list[str]]:
    """The settings that still differ inside the groups of ``split(runs, setting_keys)``: key -> their values,
    each run of such a group counted as a seed although it is another setting (``--by`` asked so)."""
    out: dict[str, set[str]] = {}
    for group in split(runs, setting_keys).values():
        for key in differing(group):
            if key not in setting_keys:
                out.setdefault(key, set()).update(value(r, key, typed(r).get(key)) for r in group)
    return {k: sorted(v) for k, v in sorted(out.items())}


def check_by(keys: Sequence[str] | None, option: str = "--by") -> list[str] | None:
    """The setting keys as given (``--by a --by b`` or ``--by a,b``); ValueError, naming ``option``
    (how the caller spells it: ``--by``, ``setting_keys``), for env, method or seed, which every
    report keeps apart or aggregates over."""
    if keys is None:
        return None
    if isinstance(keys, str):
        keys = [keys]
    found = [k for item in keys for k in str(item).split(",") if k]
    bad = [k for k in found if k in SCOPE + SEED_BOUND]
    if bad:
        raise UnknownSetting(f"{option} {bad[0]} is not allowed: expected a setting (an override key such as "
                         f"reward.space, a param or a tag); env and method are kept apart always and "
                         f"the seed is what a group's runs are aggregated over")
    return found


def check_known(runs: Sequence, keys: Sequence[str] | None, option: str = "--by") -> None:
    """UnknownSetting for the first of ``keys`` that no run among ``runs`` has as an override, a param
    or a tag (a misspelled ``--by``, which would otherwise pool every run as "(unset)")."""
    for key in keys or ():
        if all(value(r, key, typed(r).get(key)) == UNSET for r in runs):
            there = sorted({k for r in runs for k in typed(r)} | {"scale"})
            raise UnknownSetting(f"{option} {key} is not allowed: none of the {len(runs)} runs has a setting, param "
                                 f"or tag {key!r}; the settings their overrides set: {', '.join(there)}")
