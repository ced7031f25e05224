"""``hx-report claims``: every claim of the registry checked, as a table and a Markdown page with figures.

    hx-report claims [--registry studies/claims.yaml] [--exports results] [--uri URI] [--page docs/claims.md]

Runs come from the exported files under ``--exports`` (every ``*.json`` below it, hx.analysis.export,
but the equivalence records of its ``equivalence/`` folder, hx.analysis.equivalence) and, with
``--uri``, from an MLflow store too; a run that appears twice (the same env, method, seed,
scale, overrides and commit) counts once, and the report says how many it dropped; the same job at
another commit is another run (a claim's ``code:`` picks between them). The table goes to the
console; ``--page`` writes the page and one figure per claim beside it (``<page stem>/<claim>.png``).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from hx.analysis.claims import load_claims
from hx.analysis.claims_figure import figure
from hx.analysis.claims_page import figure_paths, page, table
from hx.analysis.equivalence import load_records
from hx.analysis.export import ExportedRun, dedupe, from_store, load_exports
from hx.analysis.verdicts import Verdict, check, correct


def gather(exports: list[Path], uri: str | None, experiment: str) -> tuple[list[ExportedRun], int, str]:
    """Runs from the export directories and the store; duplicates dropped. (runs, dropped, words)."""
    runs: list[ExportedRun] = []
    words = []
    for directory in exports:
        if directory.is_dir():
            found = load_exports(directory)
            runs += found
            words.append(f"{len(found)} exported runs under `{directory}`")
    if uri:
        from mlflow.tracking import MlflowClient

        found = from_store(MlflowClient(tracking_uri=uri), experiment)
        runs += found
        words.append(f"{len(found)} runs of the store {uri}")
    kept, dropped = [], []
    for commit in dict.fromkeys(str(r.identity.get("git_commit", "")) for r in runs):  # a rerun at other code
        one, twice = dedupe([r for r in runs if str(r.identity.get("git_commit", "")) == commit])  # is another run
        kept += one
        dropped += twice
    return kept, len(dropped), " and ".join(words) or "no runs"


def report(registry: Path, exports: list[Path], uri: str | None = None, experiment: str = "hx",
           page_path: Path = Path("docs/claims.md")) -> tuple[list[Verdict], str, int]:
    """Every claim checked on the runs found: (verdicts, the page's text for ``page_path``, duplicates dropped)."""
    runs, dropped, sources = gather(exports, uri, experiment)
    records = load_records([d for d in exports if d.is_dir()])
    verdicts = [check(c, runs, records) for c in load_claims(registry)]
    correct(verdicts)
    return verdicts, page(verdicts, figure_paths(verdicts, page_path), dropped, sources), dropped


def _registry(given: Path) -> Path:
    """The claims file: as given, else the source checkout's ``studies/claims.yaml``; a missing one is
    one line (hx-report's NoRuns), not a traceback."""
    from hx import config_dir
    from hx.analysis.store import NoRuns

    for candidate in (given, Path(config_dir()).parent / given):
        if candidate.is_file():
            return candidate
    raise NoRuns(
        f"no claims registry at {given} (nor in the hx checkout): pass --registry PATH to a studies/claims.yaml"
    )


def cmd_claims(args: argparse.Namespace) -> None:
    args.registry = _registry(args.registry)
    page_path = Path(args.page) if args.page else Path("docs/claims.md")
    exports = args.exports or [
        Path("results") if Path("results").is_dir() else args.registry.resolve().parent.parent / "results"
    ]
    verdicts, text, dropped = report(args.registry, exports, args.uri, args.experiment, page_path)
    print(table(verdicts))
    if dropped:
        print(f"hx-report claims: dropped {dropped} duplicate run(s) (same env, method, seed, scale and overrides)")
    if args.page:
        fig_dir = page_path.parent / page_path.stem
        fig_dir.mkdir(parents=True, exist_ok=True)
        drawn = [v for v in verdicts if any(v.runs.values())]
        import matplotlib.pyplot as plt

        for v in drawn:
            drawing = figure(v)
            drawing.savefig(fig_dir / f"{v.claim.id}.png", dpi=110)
            plt.close(drawing)  # one open figure at a time, however many claims
        page_path.write_text(text)
        print(f"hx-report claims: wrote {page_path} and {len(drawn)} figures in {fig_dir}")


def add_parser(sub) -> None:
    """Register ``claims`` on hx-report's subcommands."""
    p = sub.add_parser(
        "claims",
        help="every claim of the registry checked: statistic, interval, verdict",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("--registry", type=Path, default=Path("studies/claims.yaml"), help="the claims file")
    p.add_argument(
        "--exports",
        type=Path,
        action="append",
        help="a directory of exported runs (repeatable; default: ./results, else the registry's checkout's)",
    )
    p.add_argument("--uri", help="also read the FINISHED runs of this MLflow store")
    p.add_argument("--experiment", default="hx", help="MLflow experiment of --uri (default hx)")
    p.add_argument("--page", help="write the Markdown page here (and its figures beside it)")
    p.set_defaults(func=cmd_claims)
