"""The command line's keys and group options, checked before Hydra composes the job: a key the
config tree does not have (``sed=3``) or an option a group does not have (``method=ours_``) stops
hx-run with one line that names it and the nearest valid one, instead of Hydra's "not in struct"
traceback or its search-path listing."""
from __future__ import annotations

import difflib
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

_ABSENT = object()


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


def _search_dirs(parsed) -> tuple[list[Path], bool]:
    """The extra config directories a ``hydra.searchpath=[file://...]`` override adds, and whether it
    adds any this check cannot list (``pkg://``: then an unknown option is left to Hydra)."""
    dirs, opaque = [], False
    for override in parsed:
        if override.key_or_group != "hydra.searchpath":
            continue
        value = override.value()
        for entry in value if isinstance(value, list) else [value]:
            entry = str(entry)
            if entry.startswith("file://"):
                dirs.append(Path(entry[len("file://"):]))
            else:
                opaque = True
    return dirs, opaque


def _unknown_option(name: str, values: list[str], confs: list[Path]) -> str | None:
    """The message for the first of ``values`` that no ``<conf>/<name>/`` has a yaml for, else None."""
    options = group_options(name, confs)
    for value in values:
        if value in options or value in ("null", "None"):
            continue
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
    actually chosen. Additions (``+key=``), deletions (``~key``) and ``hydra.*`` are Hydra's.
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
    extra, opaque = _search_dirs(parsed)
    confs = [conf, *extra]
    groups = {p.name for c in confs if c.is_dir() for p in c.iterdir() if p.is_dir()}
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
    if all(OmegaConf.select(static, o.key_or_group, default=_ABSENT) is not _ABSENT for o in keys):
        return None
    try:
        with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
            cfg = compose(config_name="config", overrides=choices)
    except Exception:  # an unknown option: Hydra names it and lists the options
        return None
    return _missing_key_message(cfg, keys, groups)


def _missing_key_message(cfg: DictConfig, keys: list, groups: set[str]) -> str | None:
    """The message for the first of ``keys`` (overrides) that the composed ``cfg`` lacks, else None."""
    for override in keys:
        name = override.key_or_group
        if OmegaConf.select(cfg, name, default=_ABSENT, throw_on_missing=False) is not _ABSENT:
            continue
        text = override.input_line
        value = text.split("=", 1)[1] if text and "=" in text else "..."
        near = difflib.get_close_matches(name, _keys(cfg) + sorted(groups), n=1, cutoff=0.6)
        hint = f"did you mean {near[0]}={value}?" if near else "`hx-run --cfg job` lists every key"
        return (f"{name}={value} is not allowed: the config has no key {name!r}; {hint} "
                f"(+{name}={value} adds a new key)")
    return None
