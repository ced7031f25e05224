"""The command line's keys and group options, checked before a job runs: a key the config tree does
not have (``sed=3``) or an option a group does not have (``method=ours_``) stops hx-run with one line
that names it and the nearest valid one, instead of Hydra's "not in struct" traceback or its
search-path listing.

Group options are checked before Hydra starts (their yaml files are listed, nothing is composed). A
key that ``config.yaml`` does not set needs the composed config: for one job (no ``-m``, no addition,
hx's own tree) Hydra's composition of the job is the check, and only where it fails is the config
composed again to name the key (:func:`checked_if_composition_fails`); a sweep, an addition or a
user's tree compose for the check first, as every command line once did.
"""
from __future__ import annotations

import difflib
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NoReturn

from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf, open_dict

from hx.core.constructor_keys import constructor_keys
from hx.core.contracts import declared, implementation_name
from hx.core.searchpath import file_entries, from_environment, only_hx_tree

_ABSENT = object()
#: Groups whose options moved to a group of their own: the paper's sweep presets were options of
#: ``experiment`` and are the ``paper`` group's (``experiment=table1`` is now ``paper=table1``).
MOVED_TO = {"experiment": "paper"}


def _keys(node: DictConfig, prefix: str = "") -> list[str]:
    out = []
    for key in node.keys():
        name = prefix + str(key)
        out.append(name)
        child = node._get_node(key)
        if isinstance(child, DictConfig):
            out.extend(_keys(child, f"{name}."))
    return out


def group_options(name: str, confs: list[Path] | None = None) -> list[str]:
    """The options of group ``name``: its yaml files in every config directory searched (by default
    hx's own config tree), so that a message listing them cannot drift from the tree."""
    if confs is None:
        from hx import config_dir

        confs = [Path(config_dir())]
    return sorted({p.stem for conf in confs for p in (conf / name).glob("*.yaml")})


def _unknown_option(name: str, values: list[str], confs: list[Path]) -> str | None:
    """The message for the first of ``values`` that no ``<conf>/<name>/`` has a yaml for, else None."""
    options = group_options(name, confs)
    for value in values:
        if value in options or value in ("null", "None"):
            continue
        moved = MOVED_TO.get(name)
        if moved is not None and value in group_options(moved, confs):
            return (f"{name}={value} is not allowed: {value} is one of the paper's sweeps, which are the group "
                    f"{moved!r} now, apart from the loops; run it with: hx-run -m {moved}={value} "
                    f"({name}: {', '.join(options)}; {moved}: {', '.join(group_options(moved, confs))})")
        near = difflib.get_close_matches(value, options, n=1, cutoff=0.5)
        hint = f"did you mean {name}={near[0]}?" if near else "`hx-run --help` lists the options"
        return (f"{name}={value} is not allowed: {name} has no option {value!r}; {hint} "
                f"({name}: {', '.join(options)})")
    return None


class CommandLineKeys:
    """What a command line sets in the tree, read once: its group options, its keys and its additions
    (``+key=``), with the problems found without composing (:attr:`problem`) apart from those that need
    the composed config (:meth:`composed_message`).

    A group option must be one of the group's yaml files (every value of a sweep is checked). Keys are
    checked against the config composed with the command line's group choices only (a sweep's first
    value stands for the sweep), so keys that exist only under some option (``policy.leaf`` with
    policy=mcts) are checked against the options actually chosen. An addition (``+key=``) is checked
    as a plain key is: the class its node builds must take it (:func:`addition_message`). Forced
    additions (``++key=``), deletions (``~key``) and ``hydra.*`` are Hydra's.
    """

    def __init__(self, args: list[str], conf_dir: str | Path) -> None:
        from hydra.core.override_parser.overrides_parser import OverridesParser
        from hydra.core.override_parser.types import OverrideType

        self.conf = Path(conf_dir)
        # one job, no addition, hx's own tree: Hydra's composition of it stands for the check (module docstring)
        self.by_hydra = "-m" not in args and "--multirun" not in args and only_hx_tree(args)
        self.problem: str | None = None
        self.choices: list[str] = []
        self.keys: list = []
        self.additions: list = []
        self.groups: set[str] = set()
        words = [a for a in args if "=" in a and not a.startswith("-")]
        if not words:
            return
        try:
            parsed = OverridesParser.create().parse_overrides(words)
        except Exception:  # a syntax error: Hydra's own message says it best
            return
        extra, opaque = file_entries(parsed)
        confs = [self.conf, *from_environment(), *extra]  # HX_CONFIG_PATH's directories are searched too
        self.groups = {p.name for c in confs if c.is_dir() for p in c.iterdir() if p.is_dir()}
        is_group = lambda name: name in self.groups or (self.conf / name).is_dir()  # noqa: E731
        self.additions = [o for o in parsed if o.type == OverrideType.ADD and not o.key_or_group.startswith("hydra")
                          and not o.package and not is_group(o.key_or_group)]
        self.by_hydra = self.by_hydra and not self.additions
        for override in parsed:
            name = override.key_or_group
            if override.type != OverrideType.CHANGE or name.startswith("hydra") or override.package:
                continue
            if not is_group(name):
                self.keys.append(override)
                continue
            values = list(override.sweep_string_iterator()) if override.is_sweep_override() else \
                [override.get_value_element_as_str()]
            self.problem = self.problem or (None if opaque else _unknown_option(name, values, confs))
            self.choices.append(f"{name}={values[0]}")

    @property
    def needs_composition(self) -> bool:
        """Whether an addition or a key that ``config.yaml`` itself does not set is to be checked."""
        static = OmegaConf.load(self.conf / "config.yaml")  # the keys config.yaml sets: no compose needed
        return bool(self.additions) or any(
            OmegaConf.select(static, o.key_or_group, default=_ABSENT) is _ABSENT for o in self.keys)

    def composed_message(self, compose: Callable[[list[str]], DictConfig] | None = None) -> str | None:
        """The message for the first key the config composed with :attr:`choices` lacks, or the first
        addition nothing reads, else None. ``compose(choices)`` composes (default: hx's tree with
        Hydra's compose API); a composition that fails gives None (Hydra names the problem)."""
        if not self.keys and not self.additions:
            return None
        try:
            cfg = (compose or self._compose)(self.choices)
        except Exception:
            return None
        return _missing_key_message(cfg, self.keys, self.groups) or addition_message(cfg, self.additions)

    def _compose(self, choices: list[str]) -> DictConfig:
        from hydra import compose, initialize_config_dir

        with initialize_config_dir(config_dir=str(self.conf), version_base="1.3"):
            return compose(config_name="config", overrides=choices)

    def message(self) -> str | None:
        """Every problem of the command line: :attr:`problem`, else, where needed, :meth:`composed_message`."""
        return self.problem or (self.composed_message() if self.needs_composition else None)

    def before_hydra(self) -> str | None:
        """What to refuse before Hydra starts: :attr:`problem`, and the composed check's unless :attr:`by_hydra`."""
        return self.problem if self.by_hydra else self.message()


def unknown_key_message(args: list[str], conf_dir: str | Path) -> str | None:
    """The message for the first override that sets a key the composed config lacks or an option a
    group lacks, else None (:class:`CommandLineKeys`)."""
    return CommandLineKeys(args, conf_dir).message()


def refuse(problem: str) -> NoReturn:
    """Stop hx-run with ``problem``: exit status 2, before any run is opened."""
    print(f"hx-run: invalid configuration\n{problem}", file=sys.stderr)
    raise SystemExit(2)


@contextmanager
def checked_if_composition_fails(keys: CommandLineKeys) -> Iterator[None]:
    """Within it, a failing composition of Hydra's (a key the tree lacks: "not in struct") is answered
    with :meth:`CommandLineKeys.composed_message` when that names the problem, composed by the same Hydra
    with the command line's group choices; anything else fails as Hydra fails. So a command line whose
    job composes pays for one composition, not two; Hydra's own method is restored on the way out.
    Where Hydra's composition cannot stand for the check (not :attr:`CommandLineKeys.by_hydra`), it
    changes nothing: :meth:`CommandLineKeys.before_hydra` has checked every key."""
    if not keys.by_hydra:
        yield
        return
    from hydra._internal.hydra import Hydra

    original = Hydra.compose_config

    def compose_config(self: Hydra, config_name: str | None, overrides: list[str], *args: Any, **kwargs: Any) -> Any:
        try:
            return original(self, config_name, overrides, *args, **kwargs)
        except Exception:
            run_mode = kwargs.get("run_mode", args[0] if args else RunMode.RUN)

            def choices_only(choices: list[str]) -> DictConfig:
                cfg = original(self, config_name, choices, run_mode, with_log_configuration=False)
                with open_dict(cfg):
                    del cfg["hydra"]  # the job's keys only, as Hydra's compose API gives them
                return cfg

            problem = keys.composed_message(choices_only)
            if problem is None:
                raise
            refuse(problem)

    Hydra.compose_config = compose_config  # type: ignore[method-assign]
    try:
        yield
    finally:
        Hydra.compose_config = original  # type: ignore[method-assign]


def _missing_key_message(cfg: DictConfig, keys: list, groups: set[str]) -> str | None:
    """The message for the first of ``keys`` (overrides) that the composed ``cfg`` lacks, else None."""
    for override in keys:
        name = override.key_or_group
        if OmegaConf.select(cfg, name, default=_ABSENT, throw_on_missing=False) is not _ABSENT:
            continue
        text = override.input_line
        value = text.split("=", 1)[1] if text and "=" in text else "..."
        near = _near(cfg, name, groups)
        if near:
            hint = f"did you mean {near[0]}={value}?"
        elif _reader_takes(cfg, name):  # the class of its node takes it: adding it works
            hint = f"+{name}={value} adds it"
        else:
            hint = "`hx-run --cfg job` lists every key"
        return f"{name}={value} is not allowed: the config has no key {name!r}; {hint}"
    return None


def _near(cfg: DictConfig, name: str, groups: set[str]) -> list[str]:
    """The key nearest ``name`` that can be set to a value: a sibling (same parent) whose value is not
    a mapping, or, when the parent itself is not in the config (``modle.lr``), any such key."""
    parent, _, leaf = name.rpartition(".")
    node = OmegaConf.select(cfg, parent, default=None) if parent else cfg
    if isinstance(node, DictConfig):
        siblings = [str(k) for k in node.keys() if not isinstance(node._get_node(k), DictConfig)]
        near = difflib.get_close_matches(leaf, siblings + ([] if parent else sorted(groups)), n=1, cutoff=0.6)
        return [f"{parent}.{near[0]}" if parent else near[0]] if near else []
    values = [k for k in _keys(cfg) if not isinstance(OmegaConf.select(cfg, k), DictConfig)]
    return difflib.get_close_matches(name, values, n=1, cutoff=0.6)


def _reader(cfg: DictConfig, parent: str) -> type | None:
    """The class that reads the keys of the node at ``parent`` (a dotted path; "" the root): the class
    the node builds (``_target_``; the env's ``entry_point``) or a mapping a class declares
    (``model.fit``: the refit schedule); None when nothing takes keys the node does not already have."""
    node, cls = cfg, None
    for part in parent.split(".") if parent else ():
        child = node.get(part)
        if not isinstance(child, DictConfig):
            return None
        nested = getattr(cls, "NESTED", {}).get(part)
        target = child.get("_target_") or str(child.get("entry_point") or "").replace(":", ".") or None
        # a registered class is answered by its contract (constructor_keys reads its source): no torch
        cls = nested if nested is not None else (declared(target) if target else None)
        node = child
    return cls


def _direct_keys(cfg: DictConfig, parent: str) -> set[str]:
    node = OmegaConf.select(cfg, parent) if parent else cfg
    return {str(k) for k in node.keys()} if isinstance(node, DictConfig) else set()


def _reader_takes(cfg: DictConfig, name: str) -> bool:
    parent, _, leaf = name.rpartition(".")
    try:
        cls = _reader(cfg, parent)
    except Exception:  # a class that cannot be imported: validation says so later
        return False
    return cls is not None and leaf in constructor_keys(cls)


def addition_message(cfg: DictConfig, additions: list) -> str | None:
    """The message for the first addition (``+key=value``) that nothing would read, else None: the
    key must be a parameter that the class of its node (``model``: the model's class) takes and its
    yaml leaves out; a key the class does not take would fail when the run builds it."""
    for override in additions:
        name = override.key_or_group
        parent, _, leaf = name.rpartition(".")
        if OmegaConf.select(cfg, name, default=_ABSENT, throw_on_missing=False) is not _ABSENT:
            continue  # it is there already: Hydra says to drop the +
        if _reader_takes(cfg, name):
            continue
        text = override.input_line or ""
        value = text.split("=", 1)[1] if "=" in text else "..."
        try:
            cls = _reader(cfg, parent)
        except Exception:  # a class that cannot be imported: validation says so later
            cls = None
        new = sorted(constructor_keys(cls) - _direct_keys(cfg, parent)) if cls is not None else []
        where = f"{parent} ({implementation_name(cls)})" if cls is not None else (parent or "the top level")
        near, near_new = _near(cfg, name, set()), difflib.get_close_matches(leaf, new, n=1, cutoff=0.6)
        if near:
            hint = f"did you mean {near[0]}={value}?"
        elif near_new:
            hint = f"did you mean +{parent}.{near_new[0]}={value}?"
        else:
            hint = "`hx-run --cfg job` lists every key"
        return f"+{name}={value} is not allowed: nothing reads a new key {leaf!r} in {where}; {hint}"
    return None
