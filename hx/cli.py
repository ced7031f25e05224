"""`hx-run`: compose the config tree, validate it, dispatch to an experiment, log to MLflow."""
from __future__ import annotations

import sys
from pathlib import Path

import hydra
from omegaconf import DictConfig


def config_dir() -> str:
    """The config tree: inside the installed package (wheel), else beside it in a source checkout."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "conf", here.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return str(candidate)
    raise FileNotFoundError(
        f"hx cannot find its config tree: looked for config.yaml in {here / 'conf'} and {here.parent / 'conf'}"
    )


def _run(cfg: DictConfig) -> float | None:
    # Imported here so that `hx-run --help` stays fast.
    from hx.config import ConfigError
    from hx.validation import validate
    from hx.experiments import run_experiment

    try:
        validate(cfg)
    except ConfigError as err:
        print(f"hx-run: invalid configuration\n{err}", file=sys.stderr)
        raise SystemExit(2) from None
    return run_experiment(cfg)


def main() -> None:
    hydra.main(config_path=config_dir(), config_name="config", version_base="1.3")(_run)()


if __name__ == "__main__":
    main()
