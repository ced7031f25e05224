"""Where a user's own options are found: config directories beside hx's ``conf/``, named once in
``HX_CONFIG_PATH`` (directories separated by ``os.pathsep``; hx's Hydra plugin
``hydra_plugins/hx_config_path`` adds them to every hx command's search path) or per command with
``hydra.searchpath=[file://DIR]``. A job records the directories it searched as one
``hydra.searchpath=[...]`` override (:func:`override`), so that its printed resume command, its
``overrides`` tag and ``overrides.yaml`` find the same options without the variable.

Imports nothing beyond the standard library at import time: the plugin imports it whenever Hydra starts.
"""
from __future__ import annotations

import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

VARIABLE = "HX_CONFIG_PATH"
#: The provider name Hydra shows for the directories the variable adds (``hx-run --info searchpath``).
PROVIDER = "hx (HX_CONFIG_PATH)"
#: The provider Hydra gives the entries of a command-line ``hydra.searchpath=`` override.
COMMAND_LINE = "hydra.searchpath in command-line"
_PLAIN = re.compile(r"[\w@%+:./~-]+")  # a list element Hydra's override grammar reads unquoted


def from_environment(environ: Mapping[str, str] | None = None) -> list[Path]:
    """The directories ``HX_CONFIG_PATH`` names, absolute, in order (empty entries skipped)."""
    value = (os.environ if environ is None else environ).get(VARIABLE, "")
    return [Path(p).expanduser().absolute() for p in value.split(os.pathsep) if p.strip()]


def environment_problem(environ: Mapping[str, str] | None = None) -> str | None:
    """The message for a ``HX_CONFIG_PATH`` entry that is not a directory, else None."""
    for path in from_environment(environ):
        if not path.is_dir():
            value = (os.environ if environ is None else environ).get(VARIABLE, "")
            return (f"{VARIABLE}={value} is not allowed: {path} is not a directory; expected config "
                    f"directories (each with <group>/<option>.yaml files) separated by {os.pathsep!r}")
    return None


def is_hx_conf(entry: str) -> bool:
    """Whether a search path entry (``file:///...`` or a plain path) is hx's own config tree."""
    from hx import config_dir

    path = entry.removeprefix("file://")
    return bool(path) and Path(path).absolute() == Path(config_dir()).absolute()


def from_args(args: Sequence[str]) -> list[Path]:
    """The ``file://`` directories of a ``hydra.searchpath=[...]`` word among command-line ``args``
    (read with Hydra's override parser, imported only when there is such a word)."""
    words = [a for a in args if a.startswith("hydra.searchpath=")]
    if not words:
        return []
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(words)
    except Exception:  # a syntax error: Hydra's own message says it when the command runs
        return []
    return file_entries(parsed)[0]


def file_entries(parsed: Iterable) -> tuple[list[Path], bool]:
    """Of parsed Hydra overrides: the ``file://`` directories their ``hydra.searchpath`` adds, and
    whether it adds any other kind of entry (``pkg://``), which no directory listing can show."""
    dirs, opaque = [], False
    for word in parsed:
        if word.key_or_group != "hydra.searchpath":
            continue
        value = word.value()
        for entry in value if isinstance(value, list) else [value]:
            if str(entry).startswith("file://"):
                dirs.append(Path(str(entry).removeprefix("file://")))
            else:
                opaque = True
    return dirs, opaque


def searched(args: Sequence[str] = ()) -> list[Path]:
    """Every user config directory a command searches: ``HX_CONFIG_PATH``'s, then the command's own."""
    return unique([*from_environment(), *from_args(args)])


#: Hydra's flags that point it at another config directory, path or primary config.
OTHER_TREE_FLAGS = ("-cp", "--config-path", "-cn", "--config-name", "-cd", "--config-dir")


def only_hx_tree(args: Sequence[str]) -> bool:
    """Whether ``hx-run *args`` composes hx's own tree alone: no user config directory searched
    (``HX_CONFIG_PATH``, ``hydra.searchpath``) and no other config directory, path or name."""
    return not any(arg.split("=", 1)[0] in OTHER_TREE_FLAGS for arg in args) and not searched(args)


def unique(items: Iterable) -> list:
    """``items`` without repeats, first occurrence kept."""
    return list(dict.fromkeys(items))


def override(entries: Sequence[str]) -> str | None:
    """The override that searches ``entries`` (``file:///a/conf`` ...): ``hydra.searchpath=[...]``,
    each entry quoted where Hydra's grammar needs it; None when there is none."""
    if not entries:
        return None
    quoted = [e if _PLAIN.fullmatch(e) else "'" + e.replace("\\", "\\\\").replace("'", "\\'") + "'"
              for e in unique(entries)]
    return f"hydra.searchpath=[{','.join(quoted)}]"
