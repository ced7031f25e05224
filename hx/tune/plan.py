"""A sweep's overrides -> its searches and the jobs of each trial.

The sweep parameters (``hydra.sweeper.params`` and the command line, the command line winning, as
with Hydra's basic sweeper) split three ways:

- ``search_by`` keys (``method``): one search per value (per combination, with several keys);
- the other swept keys (``env=acrobot,antmaze``, ``seed=0,1``): every trial runs one job per
  combination of their values, the "across all tasks" of the supplement;
- single values (``scale=smoke``): passed to every job, and part of what defines a search.
"""
from __future__ import annotations

import itertools
import re
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf

from hx.core.params import ConfigError

# Fixed overrides that do not change what a search measures: resuming with another store, device or
# checkpoint interval is the same search.
NEUTRAL = ("tracking.", "checkpoint.", "hydra.", "device=", "dry_run=")


@dataclass(frozen=True)
class Combo:
    """One job of every trial: its label (``antmaze``, ``antmaze/1``) and overrides."""

    label: str
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class SearchSpec:
    """One search: its ``search_by`` values and the overrides that select them."""

    labels: dict[str, str]
    overrides: tuple[str, ...]


@dataclass(frozen=True)
class Plan:
    fixed: tuple[str, ...]
    searches: tuple[SearchSpec, ...]
    combos: tuple[Combo, ...]
    across: dict[str, list[str]]

    def settings(self) -> dict[str, Any]:
        """What defines a search's objective, besides its own labels and the search space's settings."""
        return {"fixed": sorted(o for o in self.fixed if not o.lstrip("+~").startswith(NEUTRAL)),
                "across": {k: list(v) for k, v in self.across.items()}}


def key_of(override: str) -> str:
    return override.split("=", 1)[0].lstrip("+~")


def merge(overrides: list[str] | tuple[str, ...], replacing: list[str] | tuple[str, ...]) -> list[str]:
    """``overrides`` with every key of ``replacing`` replaced by its value there (no key twice:
    Hydra refuses two overrides of one config group)."""
    keys = {key_of(o) for o in replacing}
    return [o for o in overrides if key_of(o) not in keys] + list(replacing)


def _config_value(config: DictConfig, key: str) -> str | None:
    choice = OmegaConf.select(config, f"hydra.runtime.choices.{key}", default=None)
    if choice is None:
        choice = OmegaConf.select(config, key, default=None, throw_on_missing=False)
    return None if choice is None else str(choice)


def make_plan(overrides: list, search_by: list[str], config: DictConfig) -> Plan:
    """``overrides``: Hydra's parsed ``Override`` objects of the sweep, in order (later ones win)."""
    table: dict[str, list[str]] = {}
    for override in overrides:
        key = override.get_key_element()
        if override.is_sweep_override():
            if not override.is_discrete_sweep():
                raise ConfigError(f"{key}: hydra/sweeper=hx_optuna sweeps lists of values (a,b,c) only; "
                                  "what the searches search is hydra.sweeper.search")
            table[key] = list(override.sweep_string_iterator())
        else:
            table[key] = [override.get_value_element_as_str()]
    search_values: list[list[tuple[str, str | None]]] = []
    search_keys: list[str] = []
    for key in search_by:
        if key in table:
            search_values.append([(v, f"{key}={v}") for v in table[key]])
        else:
            value = _config_value(config, key)
            if value is None:
                raise ConfigError(f"hydra.sweeper.search_by={list(search_by)!r} is not allowed: {key!r} is neither "
                                  "a sweep parameter nor a key of the config.")
            search_values.append([(value, None)])
        search_keys.append(key)
    searches = tuple(
        SearchSpec(dict(zip(search_keys, (v for v, _ in pick), strict=True)),
                   tuple(o for _, o in pick if o is not None))
        for pick in itertools.product(*search_values))
    across = {k: v for k, v in table.items() if k not in search_by and len(v) > 1}
    fixed = tuple(f"{k}={v[0]}" for k, v in table.items() if k not in search_by and len(v) == 1)
    combos = tuple(
        Combo("/".join(values) if across else "all", tuple(f"{k}={v}" for k, v in zip(across, values, strict=True)))
        for values in itertools.product(*across.values()))
    return Plan(fixed, searches, combos, across)


def metric_name(label: str) -> str:
    """A job label as part of an MLflow metric key (letters, digits, _-./ and spaces)."""
    return re.sub(r"[^\w\-./ ]", "_", label)


def path_value(path: str) -> str:
    """A path as a Hydra override value, quoted when it has characters the grammar would read."""
    if re.fullmatch(r"[\w/.\-]+", path):
        return path
    return "'" + path.replace("\\", "\\\\").replace("'", "\\'") + "'"
