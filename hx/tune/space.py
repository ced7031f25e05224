"""What a search searches: config keys, each with its bounds and the key that says whether it matters.

    search:                       # hydra.sweeper.search: name -> the key and its range
      model_lr: {key: model.lr, low: 1.0e-5, high: 1.0e-2}      # log-uniform unless log: false
      sac_lr: {key: sac.learning_rate, low: 1.0e-4, high: 1.0e-2, when: policy.sac}

A name without ``key`` is the key itself; names without dots are what the command line can reach
(``hydra.sweeper.search.model_lr.high=1e-1``).

A search searches a key when at least one of its jobs uses it: its ``when`` key (by
default the key itself) is set in that job's composed config. ``model.lr`` is not searched for
``method=rnd`` (``model=none`` has no ``lr``), and ``sac.learning_rate`` not on the chain (MCTS reads
no ``sac`` node), without the sweeper knowing any option by name. A job gets an override only for
the searched keys its own config has.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from omegaconf import DictConfig, OmegaConf

from hx.core.params import Flag, Num, fail


@dataclass(frozen=True)
class Bound:
    """One searched key: a float in ``[low, high]``, sampled log-uniformly when ``log``."""

    key: str
    low: float
    high: float
    log: bool = True
    when: str | None = None  # a config key that is set in the jobs this key matters for; None: ``key``
    name: str = ""  # its entry in hydra.sweeper.search (for messages); "": the key

    def __post_init__(self) -> None:
        where = f"hydra.sweeper.search.{self.name or self.key}"
        for name, value in (("low", self.low), ("high", self.high)):
            if not Num(low=0.0 if self.log else None).ok(value):
                fail(f"{where}.{name}", value, "a number" + (" > 0 (the search is log-uniform)" if self.log else ""))
        if not self.high > self.low:
            fail(f"{where}.high", self.high, f"a number above low={self.low:g}")
        if not Flag().ok(self.log):
            fail(f"{where}.log", self.log, Flag().expected)

    @property
    def guard(self) -> str:
        return self.when or self.key

    def matters_for(self, job_cfg: DictConfig) -> bool:
        return OmegaConf.select(job_cfg, self.guard, default=None, throw_on_missing=False) is not None

    def present_in(self, job_cfg: DictConfig) -> bool:
        return OmegaConf.select(job_cfg, self.key, default=None, throw_on_missing=False) is not None

    def midpoint(self) -> float:
        """The middle of the range (geometric when log): a dry run's stand-in for a sampled value."""
        return math.sqrt(self.low * self.high) if self.log else (self.low + self.high) / 2

    def suggest(self, trial) -> float:
        return trial.suggest_float(self.key, self.low, self.high, log=self.log)

    def describe(self) -> str:
        return f"{self.key} in [{self.low:g}, {self.high:g}]{' log-uniform' if self.log else ''}"


KNOWN = {"key", "low", "high", "log", "when"}


def parse_space(search: Mapping[str, Any] | None) -> list[Bound]:
    """``hydra.sweeper.search`` -> bounds, checked; an empty search is an error."""
    if not search:
        fail("hydra.sweeper.search", dict(search or {}), "at least one key with {low: ..., high: ...}")
    bounds = []
    for name, spec in search.items():
        if not isinstance(spec, Mapping) or not {"low", "high"} <= set(spec) or set(spec) - KNOWN:
            fail(f"hydra.sweeper.search.{name}", spec, "a mapping {low: ..., high: ...} with optional key, log, when")
        bounds.append(Bound(str(spec.get("key") or name), spec["low"], spec["high"], spec.get("log", True),
                            spec.get("when"), str(name)))
    keys = [b.key for b in bounds]
    for key in keys:
        if keys.count(key) > 1:
            fail("hydra.sweeper.search", dict(search), f"each key once ({key} is searched twice)")
    return bounds


def format_value(value: float) -> str:
    """A sampled value as a Hydra override value (``repr`` keeps every digit; 1.5e-05 parses as a float)."""
    return repr(float(value))
