"""`hx-run --help`: the groups a user picks from, one line per option (the first comment of its
config file), the internal groups hidden, and examples. Built from the config tree itself, so a new
option file appears here without an edit."""
from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from hx.cli.overrides import group_options

#: The groups a user picks, in the order a command line usually names them.
GROUPS = ("env", "method", "experiment", "paper", "scale", "model", "reward", "policy", "task_agent", "sac")
#: Groups hx chooses itself (env picks family, scale and family pick scale_family): not shown.
INTERNAL = ("family", "scale_family", "hydra")
WIDTH = 96

HEADER = """\
hx-run: model-based exploration experiments (Ratzlaff et al., ICML 2020, and its baselines).
A run is env x model x reward x policy, driven by an experiment and logged to MLflow.
Pick an option per group with group=option; -m sweeps comma-separated values; any value can be
overridden too (key.sub=value, e.g. model.ensemble_size=8 policy.leaf=rollouts)."""

FOOTER = """\
Inspect:
  hx-run --cfg job [overrides]              the composed config (add --resolve for its values)
  hx-run -m ... dry_run=true                a sweep's jobs and env steps; nothing runs
  hx-run -m paper=table2 dry_run=true       the same for one of the paper's sweeps (group paper)
Examples:
  hx-run                                    chain, method=disagreement, up to 30 episodes
  hx-run method=ours                        the paper's method (slower on a CPU)
  hx-run env=chain method=max seed=3 scale=smoke
  hx-run -m env=chain method=ours,max,disagreement,random seed=0,1,2
  hx-run env=antmaze method=max scale=small
Your own options: a config directory (<group>/<option>.yaml) named in HX_CONFIG_PATH, or
hydra.searchpath=[file://DIR] per command, and their modules on PYTHONPATH (docs/architecture.md).
Results go to the MLflow store (tracking.uri; default ./mlflow.db); each run prints the command
that opens it in the MLflow UI, its output directory and how to resume it."""


def describe(path: Path) -> str:
    """The first sentence of a config file's opening comment (Hydra directives skipped), cut to fit."""
    words: list[str] = []
    for line in path.read_text().splitlines():
        text = line.strip()
        if not text.startswith("#"):
            if words:
                break
            continue
        text = text.lstrip("#").strip()
        if text.startswith("@package"):
            continue
        words.append(text)
    joined = " ".join(words)
    joined = re.split(r"(?<!\bal)(?<!e\.g)(?<!i\.e)\. ", joined)[0]  # "et al. 2019" is no sentence end
    for stop in (": docs/", "; docs/"):
        joined = joined.split(stop)[0]
    joined = joined.rstrip(".")
    if len(joined) > WIDTH:
        joined = joined[: WIDTH - 3].rsplit(" ", 1)[0].rstrip(",;:") + "..."
    return joined


def text(conf_dir: str | Path, user_dirs: Sequence[Path] = ()) -> str:
    """The whole help page for the config tree at ``conf_dir``, with the options found in the user's
    config directories ``user_dirs`` (``HX_CONFIG_PATH``, ``hydra.searchpath``) beside hx's own, each
    marked with the directory it comes from."""
    conf = Path(conf_dir)
    dirs = [conf, *(Path(d) for d in user_dirs)]
    lines = [HEADER, "", "== Configuration groups (group=option) =="]
    if user_dirs:
        lines.append(f"(with your config directories: {', '.join(str(d) for d in user_dirs)})")
    for group in GROUPS:
        options = group_options(group, dirs)
        lines.append(f"{group}: {', '.join(options)}")
        width = max(len(o) for o in options)
        for option in options:
            source = next(d for d in dirs if (d / group / f"{option}.yaml").is_file())
            mark = "" if source == conf else f"  [from {source}]"
            lines.append(f"  {option:<{width}}  {describe(source / group / f'{option}.yaml')}{mark}")
        lines.append("")
    lines.append(FOOTER)
    return "\n".join(lines)
