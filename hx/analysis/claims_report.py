"""``hx-report claims``: every claim of the registry checked, as a table and a Markdown page with figures.

    hx-report claims [--registry studies/claims.yaml] [--exports results] [--uri URI] [--page docs/claims.md]

Runs come from the exported files under ``--exports`` (every ``*.json`` below it, hx.analysis.export)
and, with ``--uri``, from an MLflow store too; a run that appears twice (the same env, method, seed,
scale and overrides) counts once, and the report says how many it dropped. The table goes to the
console; ``--page`` writes the page and one figure per claim beside it (``<page stem>/<claim>.png``).
"""
from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from hx.analysis.claims import Claim, Verdict, check, load_claims
from hx.analysis.export import ExportedRun, dedupe, from_store, load_exports

# One colour per method, the same in every figure.
COLOURS = {"ours": "#1f77b4", "max": "#ff7f0e", "disagreement": "#2ca02c", "disagreement_diff": "#d62728",
           "icm": "#9467bd", "rnd": "#8c564b", "rnd_bonus": "#8c564b", "psne": "#e377c2", "sac": "#7f7f7f",
           "random": "#bcbd22"}
STYLES = ("-", "--", ":", "-.")
STAT_WORDS = {"auc": "area under the curve (normalized)", "reach": "step first at {level:g} of the maximum",
              "final": "final value"}


def _stat_words(claim: Claim) -> str:
    return STAT_WORDS[claim.statistic].format(level=claim.level)


def _score(verdict: Verdict, label: str) -> str:
    x = verdict.scores[label]
    if x.size == 0:
        return "not run"
    std = f" +- {_number(x.std(ddof=1))}" if x.size > 1 else ""
    cens = verdict.censored[label]
    never = f", {cens} never reached" if cens else ""
    return f"{_number(x.mean())}{std} (n={x.size}{never})"


def _commits(verdict: Verdict) -> str:
    found = Counter(
        r.identity.get("git_commit", "?")[:7] + ("-dirty" if r.identity.get("git_commit", "").endswith("dirty") else "")
        for runs in verdict.runs.values()
        for r in runs
    )
    return ", ".join(sorted(found)) or "no runs"


def table(verdicts: list[Verdict]) -> str:
    """The claims table in Markdown: claim, source, each series' statistic, published, verdict."""
    lines = ["| claim | source | statistic | hx, mean +- std over seeds | published | verdict |",
             "|---|---|---|---|---|---|"]
    for v in verdicts:
        c = v.claim
        shown = "; ".join(f"{s.label} {_score(v, s.label)}" for s in c.series)
        published = "; ".join(f"{k} {val}" for k, val in c.published.items()) or "-"
        pairs = "; ".join(
            f"{p.better} vs {p.than}: {p.verdict}"
            + (f" ({_number(p.difference, True)} [{_number(p.low, True)}, {_number(p.high, True)}])"
               if np.isfinite(p.difference)
               else f" ({p.reason})")
            for p in v.comparisons
        )
        lines.append(f"| {c.id}: {c.says} | {c.source} | {_stat_words(c)} of {c.metric} | {shown} | {published} | "
                     f"**{v.verdict}**: {pairs} |")
    return "\n".join(lines) + "\n"


def figure(verdict: Verdict):
    """The claim's metric over steps: mean +- std shaded over seeds, one colour per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    claim = verdict.claim
    fig, ax = plt.subplots(figsize=(6, 3.8))
    used: Counter = Counter()
    for series in claim.series:
        runs = verdict.runs[series.label]
        if not runs:
            continue
        curves = [r.curve(claim.metric) for r in runs]
        grid = np.unique(np.concatenate([np.asarray(s, dtype=float) for s, _ in curves]))  # (T,)
        values = np.stack([np.interp(grid, s, v) for s, v in curves])  # (seeds, T)
        mean, std = values.mean(0), values.std(0, ddof=1) if len(runs) > 1 else np.zeros(grid.size)
        colour = COLOURS.get(series.method, "#17becf")
        style = STYLES[used[series.method] % len(STYLES)]
        used[series.method] += 1
        ax.plot(grid, mean, style, color=colour, label=f"{series.label} (n={len(runs)})")
        low, high = mean - std, mean + std
        if claim.statistic in ("auc", "reach"):  # the metric has a range: coverage in [0, maximum]
            low, high = np.clip(low, 0, claim.maximum), np.clip(high, 0, claim.maximum)
        ax.fill_between(grid, low, high, color=colour, alpha=0.2, linewidth=0)
    ax.set_xlabel(claim.xlabel)
    ax.set_ylabel(claim.metric)
    ax.set_title(f"{claim.id} ({claim.source})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.text(
        0.01,
        0.01,
        f"env={claim.env} scale={claim.scale}; commit {_commits(verdict)}; mean +- std over seeds",
        fontsize=6,
        color="#555555",
    )
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    return fig


def _number(v: float, sign: bool = False) -> str:
    """A number for the page: whole numbers, and anything of 1000 or more (returns, steps), without
    decimals; the rest (areas, episodes' means) to 3 digits. ``sign``: always with its sign."""
    plus = "+" if sign else ""
    whole = (float(v).is_integer() or abs(v) >= 1000) and abs(v) < 1e7
    return f"{v:{plus}.0f}" if whole else f"{v:{plus}.3g}"


def seed_table(verdict: Verdict) -> str:
    """The claim's statistic per seed: the defaults' rows (what the verdict compares), then each
    ablation's (none of which enters the verdict), with the overrides each ablation adds."""
    rows = verdict.per_seed
    seeds = sorted({s for r in rows for s in r.per_seed})
    head = ["setting", "series", *(f"seed {s}" for s in seeds), "mean"]
    claim = verdict.claim
    compared = [claim.better, *claim.than]
    words = (f"The {_stat_words(claim)} per seed: the defaults' rows of {', '.join(compared)} are what the "
             "verdict compares")
    if any(r.series not in compared for r in rows if r.setting == "defaults"):
        words += " (the others are context)"
    if any(r.setting != "defaults" for r in rows):
        words += "; the ablations' rows are not part of it"
    if any(r.never for r in rows):
        words += "; (never): the run did not get there, its budget counts (a lower bound)"
    out = [words + ".", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        setting = r.setting + (f" (`{' '.join(r.overrides)}`)" if r.overrides else "")
        cells = [_number(r.per_seed[s]) + (" (never)" if s in r.never else "") if s in r.per_seed else "-"
                 for s in seeds]
        values = list(r.per_seed.values())
        average = float(np.mean(values))
        whole = all(float(v).is_integer() for v in values) and abs(average) >= 1000  # a step, not 5.6 episodes
        mean = f"{average:.0f}" if whole else _number(average)
        out.append("| " + " | ".join([setting, r.series, *cells, mean]) + " |")
    return "\n".join(out)


def page(verdicts: list[Verdict], figures: dict[str, str], dropped: int, sources: str) -> str:
    """The Markdown page: how it was made, the table, then each claim with its figure and notes."""
    counts = Counter(v.verdict for v in verdicts)
    out = [
        "# What hx says about the paper's claims",
        "",
        "Generated by `hx-report claims --page docs/claims.md` from " + sources + ". Each claim's verdict is "
        "the stratified bootstrap interval (95 %) of the difference of the two series' means over seeds: "
        "**holds** when it excludes 0 on the claimed side, **contradicted** when it excludes 0 on the other, "
        "**inconclusive** otherwise (or with fewer than 2 seeds a side), **not measured** without runs. "
        "The registry is `studies/claims.yaml`; "
        "how its runs are made, what they cost and what `scale=small` leaves out: [claims_study.md](claims_study.md); "
        "the same study at paper scale on a Slurm cluster, one command, with the GPU-hours each run needs: "
        "[claims_study.md, paper scale](claims_study.md#the-same-study-at-paper-scale-on-a-cluster).",
        "",
        f"Verdicts: {counts.get('holds', 0)} hold, {counts.get('contradicted', 0)} contradicted, "
        f"{counts.get('inconclusive', 0)} inconclusive, {counts.get('not measured', 0)} not measured yet."
        + (f" {dropped} duplicate run(s) were dropped (one run per env, method, seed, scale and overrides)."
           if dropped
           else ""),
        "",
        table(verdicts),
    ]
    for v in verdicts:
        c = v.claim
        out += [
            f"## {c.id}",
            "",
            f"*{c.source}*: {c.says}.",
            "",
            f"Statistic: the {_stat_words(c)} of `{c.metric}` per run (env={c.env}, scale={c.scale}; "
            + (f"runs at commit {_commits(v)})." if any(v.runs.values()) else "no runs yet)."),
            "",
        ]
        if c.id in figures:
            out += [f"![{c.id}]({figures[c.id]})", ""]
        if v.per_seed:
            out += [seed_table(v), ""]
        if c.notes:
            out += [c.notes.strip(), ""]
    return "\n".join(out)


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
    kept, dropped = dedupe(runs)
    return kept, len(dropped), " and ".join(words) or "no runs"


def report(registry: Path, exports: list[Path], uri: str | None = None, experiment: str = "hx",
           page_path: Path = Path("docs/claims.md")) -> tuple[list[Verdict], str, int]:
    """Every claim checked on the runs found: (verdicts, the page's text for ``page_path``, duplicates dropped)."""
    runs, dropped, sources = gather(exports, uri, experiment)
    verdicts = [check(c, runs) for c in load_claims(registry)]
    figures = {v.claim.id: f"{page_path.stem}/{v.claim.id}.png" for v in verdicts if any(v.runs.values())}
    return verdicts, page(verdicts, figures, dropped, sources), dropped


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
        for v in drawn:
            figure(v).savefig(fig_dir / f"{v.claim.id}.png", dpi=110)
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
