"""What a sweep compares, read from its overrides: the name, params and grouping tag of its parent run.

A sweep's overrides are the preset's grid (``hydra.sweeper.params``, e.g. ``paper=table1``'s) and
the words typed after ``hx-run -m``, the typed ones winning for a key in both. A key with several
values (``method=ours,disagreement``, ``seed=range(0,3)``) is *swept*; one with a single value is
*fixed*. Where the sweep's files, store and compute go (hx.analysis.export.PATH_OVERRIDES:
``hydra.*``, ``tracking.*``, ...) is neither: it says nothing about what is compared.

:func:`read` gives a :class:`SweepSpec`; its :meth:`~SweepSpec.name` is the parent run's name
(``method=ours,disagreement env=acrobot seed=0,1``; a preset first: ``paper=table1`` gives ``table1 ...``), its
:meth:`~SweepSpec.params` the parent's params (a swept key's value list, a fixed key's value), and
:meth:`~SweepSpec.group_keys` the swept keys other than the seed: what its jobs are compared by.
"""
from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from omegaconf import DictConfig, OmegaConf

GROUP_TAG = "hx.group_by"  # on the parent: the swept keys its jobs are compared by, space-separated
NAME_LIMIT = 120  # characters of a parent run's name; longer names are cut with "..."
VALUES_LIMIT = 48  # characters of one swept key's values in the name; the rest is counted as "+N"
PRESET_KEYS = ("experiment.sweep", "paper.sweep", "sweep.name")  # where a paper preset may keep its name
_INVALID = re.compile(r"[^/\w.\- :]")  # MLflow param and metric names: alphanumerics, _ - . space / :


def preset_name(config: DictConfig) -> str | None:
    """The paper preset's sweep name (``chain``, ``table1``, ...) or None; read from whichever of
    :data:`PRESET_KEYS` the config has, so that a preset group that moves keeps being found."""
    for key in PRESET_KEYS:
        found = OmegaConf.select(config, key, default=None, throw_on_missing=False)
        if isinstance(found, str) and found:
            return found
    return None


def mlflow_key(text: str) -> str:
    """``text`` as an MLflow param or metric name: ``=`` read as ``:``, any other character MLflow
    refuses (``@``, ``,``, ``+``) as ``_``, and no ``//`` or ``..`` that a path would collapse."""
    out = _INVALID.sub("_", text.replace("=", ":"))
    out = re.sub(r"/{2,}", "/", out).replace("..", "_.").strip("/")
    return out or "_"


@dataclass(frozen=True)
class SweepSpec:
    """A sweep's overrides, in the order given (the preset's grid first): key -> its values, and which
    keys are swept; ``preset`` the paper preset's name, if any."""

    values: dict[str, list[str]] = field(default_factory=dict)
    swept: frozenset[str] = frozenset()
    preset: str | None = None

    def name(self) -> str:
        """``[preset ]k=v1,v2 k2=v ...``: every key in order, shortened to :data:`NAME_LIMIT`; a fixed
        ``paper=<preset>`` (any fixed key whose value is the preset's name) is the leading name; "sweep"
        when nothing was given."""
        words = [self.preset] if self.preset else []
        words += [f"{k}={_shown(v)}" for k, v in self.values.items() if not (k not in self.swept and
                                                                             v == [self.preset])]
        name = " ".join(words) or "sweep"
        return name if len(name) <= NAME_LIMIT else name[:NAME_LIMIT - 3].rstrip(" ,") + "..."

    def params(self) -> dict[str, str]:
        """Param name (:func:`mlflow_key` of the key) -> its values joined by "," (one for a fixed key)."""
        return {mlflow_key(k): ",".join(v) for k, v in self.values.items()}

    def group_keys(self) -> list[str]:
        """The swept keys other than those that change from seed to seed (hx.analysis.settings.SEED_BOUND)."""
        from hx.analysis.settings import SEED_BOUND

        return [k for k in self.values if k in self.swept and k not in SEED_BOUND]


def _shown(values: Sequence[str]) -> str:
    """``a,b,c``; past :data:`VALUES_LIMIT` characters the first values and ``+N`` for the rest."""
    text = ",".join(values)
    if len(text) <= VALUES_LIMIT:
        return text
    kept: list[str] = []
    for value in values:
        if len(",".join([*kept, value])) > VALUES_LIMIT - 4:
            break
        kept.append(value)
    return ",".join(kept) + f",+{len(values) - len(kept)}"


def _text(value: Any) -> str:
    """One parsed override value as a user types it (``true``, not Python's ``True``)."""
    from hydra.core.override_parser.types import Override

    return str(value).lower() if isinstance(value, bool) else Override._get_value_element_as_str(value)


def _words(grid: Mapping[str, Any] | None, typed: Sequence[str]) -> list[str]:
    """The preset's grid as override words, then the typed words (a later word of a key wins)."""
    return [f"{k}={str(v).lower() if isinstance(v, bool) else v}" for k, v in (grid or {}).items()] + list(typed)


def read(typed: Sequence[str], grid: Mapping[str, Any] | None = None, preset: str | None = None) -> SweepSpec:
    """The :class:`SweepSpec` of a sweep started with the override words ``typed`` over the preset's
    grid ``grid`` (``hydra.sweeper.params``: key -> "v1,v2"). A value Hydra cannot list (an Optuna
    ``interval(0.1,1)``) is kept as typed, as one swept value; a word Hydra cannot parse is left out."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from hx.analysis.export import PATH_OVERRIDES

    kept = [w for w in _words(grid, typed) if not w.lstrip("+~").startswith(PATH_OVERRIDES)]
    values: dict[str, list[str]] = {}
    swept: set[str] = set()
    parser = OverridesParser.create()
    for word in kept:
        try:
            override, = parser.parse_overrides([word])
        except Exception:  # a word another sweeper reads in its own syntax: not part of the description
            continue
        key = override.get_key_element().lstrip("+~")
        values.pop(key, None)  # a later word of a key wins, in its place
        swept.discard(key)
        if override.is_delete():
            values[key] = ["(deleted)"]
        elif override.is_sweep_override():
            swept.add(key)
            try:
                values[key] = [_text(v) for v in override.sweep_iterator()]
            except Exception:  # an interval or another sweep that has no list of values
                values[key] = [override.get_value_string()]
        else:
            values[key] = [_text(override.value())]
    return SweepSpec(values, frozenset(swept), preset)


def of_config(config: DictConfig) -> SweepSpec:
    """The :class:`SweepSpec` of the multirun whose composed (Hydra) config is ``config``."""
    grid = OmegaConf.select(config, "hydra.sweeper.params", default=None)
    grid = OmegaConf.to_container(grid) if isinstance(grid, DictConfig) else None
    return read(list(config.hydra.overrides.task), grid, preset_name(config))  # type: ignore[arg-type]
