"""hx: model-based exploration experiments."""
from __future__ import annotations

from pathlib import Path


def config_dir() -> str:
    """The config tree: inside the installed package (wheel), else beside it in a source checkout."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return str(candidate)
    raise FileNotFoundError(
        f"hx cannot find its config tree: looked for config.yaml in {here / 'conf'} and {here.parent / 'conf'}"
    )
