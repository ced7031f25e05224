"""Hydra's run mode read from the command line, without composing the config tree for it.

Before Hydra composes a job's config it composes the whole tree once more, only to read
``hydra.mode`` (``Hydra.get_mode`` in Hydra 1.3): a second composition in every ``hx-run``, about a
fifth of a refusal's time. No config in hx's own tree sets ``hydra.mode`` (tests/test_run_mode.py
composes every preset to check it), so there the mode is the command line's: ``-m`` or not, which is
what Hydra concludes from a tree that sets none. Where something else could set it - a ``hydra.mode``
override, a user's config directory (``HX_CONFIG_PATH`` or ``hydra.searchpath``), another config
directory, path or name - Hydra composes for it as before.
"""
from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

from hx.core import searchpath


def mode_is_the_command_lines(args: Sequence[str]) -> bool:
    """Whether no config that ``hx-run *args`` composes can set ``hydra.mode`` (module docstring)."""
    return searchpath.only_hx_tree(args) and not any(arg.lstrip("+~").startswith("hydra.mode") for arg in args)


@contextmanager
def command_line_mode(args: Sequence[str]) -> Iterator[None]:
    """Within it, Hydra takes the run mode from the command line when ``args`` allow it
    (:func:`mode_is_the_command_lines`); Hydra's own ``get_mode`` is restored on the way out."""
    if not mode_is_the_command_lines(args):
        yield
        return
    from hydra._internal.hydra import Hydra

    original = Hydra.get_mode
    Hydra.get_mode = _unset  # type: ignore[method-assign]
    try:
        yield
    finally:
        Hydra.get_mode = original  # type: ignore[method-assign]


def _unset(self: object, config_name: str | None, overrides: list[str]) -> None:
    """What ``Hydra.get_mode`` returns for a tree that sets no ``hydra.mode``: None, and Hydra then
    runs one job, or a multirun under ``-m``."""
    return None
