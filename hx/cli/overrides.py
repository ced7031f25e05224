"""The command line's keys and group options, checked before Hydra composes the job: a key the
config tree does not have (``sed=3``) or an option a group does not have (``method=ours_``) stops
hx-run with one line that names it and the nearest valid one, instead of Hydra's "not in struct"
traceback or its search-path listing."""
from __future__ import annotations

import difflib
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from hx.core.constructor_keys import constructor_keys
from hx.core.contracts import declared, implementation_name
from hx.core.searchpath import file_entries, from_environment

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


def unknown_key_message(args: list[str], conf_dir: str | Path) -> str | None:
    """The message for the first override that sets a key the composed config lacks, else None.

    A group option must be one of the group's yaml files (every value of a sweep is checked).
    Group choices are composed first (a sweep's first value stands for the sweep), so keys that
    exist only under some option (``policy.leaf`` with policy=mcts) are checked against the options
    actually chosen. An addition (``+key=``) is checked as a plain key is: the class its node builds
    must take it (:func:`addition_message`). Forced additions (``++key=``), deletions (``~key``) and
    ``hydra.*`` are Hydra's.
    """
    from hydra import compose, initialize_config_dir
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.core.override_parser.types import OverrideType

    words = [a for a in args if "=" in a and not a.startswith("-")]
    if not words:
        return None
    try:
        parsed = OverridesParser.create().parse_overrides(words)
    except Exception:  # a syntax error: Hydra's own message says it best
        return None
    conf = Path(conf_dir)
    extra, opaque = file_entries(parsed)
    extra = [*from_environment(), *extra]  # HX_CONFIG_PATH's directories are searched too
    confs = [conf, *extra]
    groups = {p.name for c in confs if c.is_dir() for p in c.iterdir() if p.is_dir()}
    additions = [o for o in parsed if o.type == OverrideType.ADD and not o.key_or_group.startswith("hydra")
                 and not o.package and not (o.key_or_group in groups or (conf / o.key_or_group).is_dir())]
    choices, keys = [], []
    for override in parsed:
        name = override.key_or_group
        if override.type != OverrideType.CHANGE or name.startswith("hydra") or override.package:
            continue
        if name in groups or (conf / name).is_dir():
            values = list(override.sweep_string_iterator()) if override.is_sweep_override() else \
                [override.get_value_element_as_str()]
            problem = None if opaque else _unknown_option(name, values, confs)
            if problem:
                return problem
            choices.append(f"{name}={values[0]}")
        else:
            keys.append(override)
    static = OmegaConf.load(conf / "config.yaml")  # the keys config.yaml itself sets: no compose needed
    if not additions and all(OmegaConf.select(static, o.key_or_group, default=_ABSENT) is not _ABSENT for o in keys):
        return None
    try:
        with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
            cfg = compose(config_name="config", overrides=choices)
    except Exception:  # an unknown option: Hydra names it and lists the options
        return None
    return _missing_key_message(cfg, keys, groups) or addition_message(cfg, additions)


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
