"""Declared parameters: every option class lists the rules of its own parameters once.

A model, reward or policy class sets ``GROUP`` (its config group, for messages) and ``PARAMS``
(constructor argument -> :class:`Rule`). Its constructor checks its arguments with
:meth:`Declared.check_params`, and start-up validation (:mod:`hx.cli.validation`) calls the same
classmethod on the composed config's values before any run is opened or any compute starts, so a
constraint is written in one place. ``PARAMS`` of base classes are inherited (a subclass adds to
them); a class with checks across parameters overrides :meth:`Declared.check_params` and calls
``super()``.

    class MyPolicy(ExplorationPolicy):
        PARAMS = {"horizon": Num(low=1, integer=True), "mode": OneOf("fast", "exact")}
"""
from __future__ import annotations

import dataclasses
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, NoReturn


class ConfigError(ValueError):
    """A config value that cannot work, with the key, the value and what is allowed; ``key`` is the
    config key at fault when the error came from :func:`refuse` (None otherwise)."""

    def __init__(self, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


def refuse(key: str, value: Any, reason: str) -> NoReturn:
    """Raise the one error format of hx's config checks: the key, the value, why not."""
    raise ConfigError(f"{key}={value!r} is not allowed: {reason}.", key=key)


def fail(key: str, value: Any, expected: str) -> NoReturn:
    """:func:`refuse` with what is expected."""
    refuse(key, value, f"expected {expected}")


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def spoken(values) -> str:
    """``a, b or c``."""
    items = [str(v) for v in values]
    return items[0] if len(items) == 1 else f"{', '.join(items[:-1])} or {items[-1]}"


class Rule:
    """What one parameter may be: :meth:`ok` and the words for it (``expected``)."""

    expected: str = "a valid value"

    def ok(self, value: Any) -> bool:
        raise NotImplementedError


@dataclass(frozen=True)
class Num(Rule):
    """A number (an integer with ``integer``) above ``low`` (at least, with ``closed``), at most
    ``high``; ``None`` allowed with ``optional``."""

    low: float | None = None
    high: float | None = None
    integer: bool = False
    closed: bool = False
    optional: bool = False

    def ok(self, value: Any) -> bool:
        if value is None:
            return self.optional
        if not (_is_number(value) and (isinstance(value, numbers.Integral) or not self.integer)):
            return False
        if self.low is not None and (value < self.low if self.closed else value <= self.low):
            return False
        return self.high is None or value <= self.high

    @property
    def expected(self) -> str:  # type: ignore[override]
        words = "an integer" if self.integer else "a number"
        if self.low is not None:
            words += f" {'>=' if self.closed else '>'} {self.low:g}"
        if self.high is not None:
            words += f"{' and' if self.low is not None else ''} <= {self.high:g}"
        return f"null or {words}" if self.optional else words


def Int(low: int = 1, **kwargs: Any) -> Num:  # reads as a type in PARAMS
    """An integer >= ``low``."""
    return Num(low=low, integer=True, closed=True, **kwargs)


@dataclass(frozen=True)
class OneOf(Rule):
    """One of the given values."""

    values: tuple

    def __init__(self, *values: Any) -> None:
        object.__setattr__(self, "values", tuple(values))

    def ok(self, value: Any) -> bool:
        return value in self.values

    @property
    def expected(self) -> str:  # type: ignore[override]
        return spoken(self.values)


@dataclass(frozen=True)
class Flag(Rule):
    """true or false."""

    expected: str = "true or false"

    def ok(self, value: Any) -> bool:
        return isinstance(value, bool)


@dataclass(frozen=True)
class Text(Rule):
    """A non-empty string."""

    expected: str = "a non-empty string"

    def ok(self, value: Any) -> bool:
        return isinstance(value, str) and bool(value.strip())


@dataclass(frozen=True)
class Sizes(Rule):
    """A non-empty list of positive integers (layer widths)."""

    expected: str = "a non-empty list of positive integers"

    def ok(self, value: Any) -> bool:
        try:
            items = list(value)
        except TypeError:
            return False
        return bool(items) and all(isinstance(h, int) and not isinstance(h, bool) and h >= 1 for h in items)


@dataclass(frozen=True)
class AnyOf(Rule):
    """Any of the given rules (``AnyOf(Num(low=0), OneOf("auto"))``)."""

    rules: tuple

    def __init__(self, *rules: Rule) -> None:
        object.__setattr__(self, "rules", tuple(rules))

    def ok(self, value: Any) -> bool:
        return any(rule.ok(value) for rule in self.rules)

    @property
    def expected(self) -> str:  # type: ignore[override]
        return spoken([rule.expected for rule in self.rules])


class Declared:
    """Mixin of the option classes: ``GROUP`` and ``PARAMS``, checked by :meth:`check_params`."""

    GROUP: ClassVar[str] = ""
    PARAMS: ClassVar[Mapping[str, Rule]] = {}
    #: parameters that are mappings of another declared class's parameters (``fit`` -> FitSchedule)
    NESTED: ClassVar[Mapping[str, type[Declared]]] = {}

    @classmethod
    def rules(cls) -> dict[str, Rule]:
        """Every declared rule of the class and its bases (a subclass's rule wins)."""
        merged: dict[str, Rule] = {}
        for klass in reversed(cls.__mro__):
            merged.update(vars(klass).get("PARAMS", {}))
        return merged

    @classmethod
    def check_params(cls, params: Mapping[str, Any], group: str | None = None) -> None:
        """Raise :class:`ConfigError` naming ``<group>.<key>`` (``group`` defaults to ``GROUP``),
        the value and what is expected, for the first of ``params`` that breaks its rule. Keys
        without a rule pass."""
        group = cls.GROUP if group is None else group
        prefix = f"{group}." if group else ""
        for key, rule in cls.rules().items():
            if key in params and not rule.ok(params[key]):
                fail(f"{prefix}{key}", params[key], rule.expected)
        for key, nested in cls.NESTED.items():
            if isinstance(params.get(key), Mapping):
                nested.check_params(params[key], f"{prefix}{key}")


class Settings(Declared):
    """Base of the dataclasses of declared parameters (``SACSettings``, ``AgentTerms``): each checks
    its values when made, and :meth:`create` builds one from itself, a mapping of its fields (a
    DictConfig too; a ``name`` key is the option's label and ignored), or None (the defaults)."""

    def __post_init__(self) -> None:
        self.check_params(dataclasses.asdict(self))  # type: ignore[call-overload]

    @classmethod
    def prepare(cls, kwargs: dict[str, Any]) -> dict[str, Any]:
        """The fields as the constructor takes them (a subclass converts what it must)."""
        return kwargs

    @classmethod
    def create(cls, given: Any) -> Any:
        if given is None:
            return cls()
        if isinstance(given, cls):
            return given
        allowed = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(given) - allowed - {"name"})
        if unknown:
            raise ValueError(f"{cls.GROUP} has unknown keys {unknown}; allowed: {sorted(allowed)}")
        return cls(**cls.prepare({k: v for k, v in dict(given).items() if k in allowed}))
