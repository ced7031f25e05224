"""``hx-report``: the paper's tables and curves from the MLflow store, beside the published numbers.

    hx-report table1 [--parent RUN_ID | --sweep NAME]   SAC settings per method (configs, or runs' params)
    hx-report table2 [--parent RUN_ID]                  Table 2 (+ return curves)
    hx-report chain  [--parent RUN_ID]                  episodes to full coverage on the chain (+ curves)
    hx-report curves [--parent RUN_ID]                  coverage / return curves of one sweep
    hx-report explore [--parent RUN_ID] [--env ENV]     final count per env, method and setting (exploration)
    hx-report lr [--search NAME] [--storage URL]        best learning rates per method (paper=lr_search)
    hx-report claims [--exports DIR] [--page PATH]      the supplement's claims checked (studies/claims.yaml)

Without ``--parent``, table2 and chain read the newest sweep of that name (``hx-run -m
paper=table2``), else every matching run in the store; curves reads the newest sweep of any name;
explore reads every exploration run of the continuous envs (of ``--env`` only, if given).
Every command counts one run per (method, env, seed, scale and every other override): a rerun's
duplicate is dropped, and the table's notes say so; the notes name the scales of the runs counted,
and ``--scale NAME`` (smoke, small, paper) reads only the runs of that scale. A method's runs that
differ in an override other than the seed (an ablation: ``reward.space=next_state,output``) are
never counted as seeds of one: each setting is a row (a curve) of its own, labelled by what differs;
``--by KEY`` (explore, curves) groups by the settings named and says which others it pools.
Each command prints its table and writes ``<out>/<name>.md``, ``.csv`` (and ``.png``) to ``--out``
(default ``reports/<name>``); with a sweep parent run, the files are also logged on it as artifacts
(under ``report/<name>``). The store: ``--uri``, else ``$MLFLOW_TRACKING_URI``, else ``./mlflow.db``.
Exit status 1 when the store has no matching runs, 2 for a ``--by`` that no run has.
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from hx.analysis import settings, store
from hx.analysis.selection import Selection, chain_per_setting, counted, noted, pooled_notes, select, table2_per_setting
from hx.analysis.store import NoRuns


def _write(name: str, out: Path, files: dict[str, str], figures: dict[str, object]) -> list[Path]:
    from hx.analysis.curves import save

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for filename, text in files.items():
        path = out / filename
        path.write_text(text)
        paths.append(path)
    for filename, fig in figures.items():
        paths.append(save(fig, out / filename))
    return paths


def _finish(client, args, name: str, text: str, paths: list[Path], parent_id: str | None) -> None:
    print(text, end="")
    print(f"[hx-report] wrote {', '.join(str(p) for p in paths)}")
    if parent_id and not args.no_log:
        try:
            for path in paths:
                client.log_artifact(parent_id, str(path), f"report/{name}")
            print(f"[hx-report] logged them on sweep run {parent_id} (artifacts report/{name})")
        except Exception as err:  # a read-only or remote store: the files are still written
            print(f"[hx-report] could not log the files on run {parent_id}: {type(err).__name__}: {err}",
                  file=sys.stderr)


def _out(args, name: str) -> Path:
    return Path(args.out) if args.out else Path("reports") / name


def cmd_table1(args) -> None:
    from hx.analysis.paper_tables import table1

    client, selection = None, None
    if args.parent or args.sweep:
        client = store.connect(args.uri)
        selection = select(client, args, None, None)
        table = noted(table1(runs=selection.runs, source=selection.source), selection)
    else:
        table = table1()
    paths = _write("table1", _out(args, "table1"), {"table1.md": table.markdown(), "table1.csv": table.csv()}, {})
    _finish(client, args, "table1", table.text(), paths, selection.parent_id if selection else None)


def cmd_table2(args) -> None:
    from hx.analysis.curves import return_curves

    client = store.connect(args.uri)
    selection = select(client, args, "table2", {"kind": "transfer", "env": "halfcheetah"})
    table = noted(table2_per_setting(selection.runs, source=selection.source), selection)
    if not any(r["n"] for r in table.records or ()):
        raise NoRuns(f"none of {selection.source} ({len(selection.runs)} runs) is a finished run of a Table 2 cell "
                     "(a transfer run of method ours or sac with final_return)\n" + table.text())
    fig = return_curves(selection.runs, client=client, title="HalfCheetah: evaluation return after transfer")
    md = table.markdown() + "\n![evaluation return vs environment steps](table2.png)\n"
    paths = _write("table2", _out(args, "table2"), {"table2.md": md, "table2.csv": table.csv()}, {"table2.png": fig})
    _finish(client, args, "table2", table.text(), paths, selection.parent_id)


def cmd_chain(args) -> None:
    from hx.analysis.curves import coverage_curves

    client = store.connect(args.uri)
    selection = select(client, args, "chain", {"kind": "explore", "env": "chain"})
    table = noted(chain_per_setting(selection.runs, source=selection.source), selection)
    if not table.rows:
        raise NoRuns(f"none of {selection.source} logged final_transitions_explored (a chain explore run)")
    fig = coverage_curves(selection.runs, "transitions_explored", client=client,
                          title="The chain: transitions explored")
    md = table.markdown() + "\n![transitions explored vs episodes](chain.png)\n"
    paths = _write("chain", _out(args, "chain"), {"chain.md": md, "chain.csv": table.csv()}, {"chain.png": fig})
    _finish(client, args, "chain", table.text(), paths, selection.parent_id)


def cmd_explore(args) -> None:
    from hx.analysis.exploration import exploration, profile_plot

    client = store.connect(args.uri)
    if args.parent or args.sweep:
        selection = select(client, args, None, None)
    else:
        runs = store.find_runs(client, args.experiment, kind="explore", env=args.env)
        where = f"the explore runs{f' of env={args.env}' if args.env else ''} in experiment {args.experiment!r}"
        selection = Selection(runs, None, where)
        if runs:
            selection = counted(selection, args.scale)
    runs = [r for r in selection.runs if not args.env or r.data.tags.get("env") == args.env]
    settings.check_known(runs, args.by)
    table = noted(exploration(runs, source=selection.source, setting_keys=args.by), selection)
    if not table.rows:
        hint = "; the chain's table is `hx-report chain`" if args.env == "chain" else ""
        raise NoRuns(
            f"no finished exploration run of a continuous env among {selection.source} ({len(runs)} runs){hint}"
        )
    fig = profile_plot(runs, setting_keys=args.by)
    md = table.markdown() + "\n![performance profile of final coverage](explore.png)\n"
    paths = _write(
        "explore", _out(args, "explore"), {"explore.md": md, "explore.csv": table.csv()}, {"explore.png": fig}
    )
    _finish(client, args, "explore", table.text(), paths, selection.parent_id)


CURVES = (  # (metric, file stem, what)
    ("coverage", "coverage", "coverage vs environment steps"),
    ("transitions_explored", "chain_coverage", "transitions explored vs episodes (chain)"),
    ("eval/return", "returns", "evaluation return vs environment steps"),
)


def cmd_curves(args) -> None:
    from hx.analysis import curves as cv

    client = store.connect(args.uri)
    selection = select(client, args, None, None)
    settings.check_known(selection.runs, args.by)
    figures: dict[str, object] = {}
    csv_parts: list[str] = []
    lines = [f"### Curves of {selection.source}", ""]
    for key, stem, what in CURVES:
        runs = cv.runs_with(selection.runs, key)
        if not runs:
            continue
        by: tuple[str, ...]
        by, panel = (("method", "transfer.warmup"), "transfer.agent.name") if key == "eval/return" else \
            (("method",), "env")
        data = cv.collect(runs, key, client=client, by=by, panel=panel, setting_keys=args.by)
        figures[f"{stem}.png"] = cv.draw(data, key, by=by, panel=panel)
        body = cv.to_csv(data, by).splitlines()
        csv_parts += ([f"metric,{body[0]}"] if not csv_parts else []) + [f"{key},{line}" for line in body[1:]]
        lines += [f"- {what}: {len(runs)} runs", *[f"  - {g}" for g in cv.groups_text(data, by, panel)], "",
                  f"![{what}]({stem}.png)", ""]
        lines += [f"- {note}" for note in pooled_notes(runs, (panel, *by), args.by)]
    if not figures:
        raise NoRuns(f"none of {selection.source} logged coverage, transitions_explored or eval/return")
    lines += ["- A curve's runs never differ in a setting: runs of one method that differ in an override other "
              "than the seed are curves of their own, labelled by it (--by KEY picks the settings)."]
    lines += [f"- {note}" for note in selection.notes] + [""]
    text = "\n".join(lines) + "\n"
    paths = _write(
        "curves", _out(args, "curves"), {"curves.md": text, "curves.csv": "\n".join(csv_parts) + "\n"}, figures
    )
    _finish(client, args, "curves", text, paths, selection.parent_id)


SWEEP_TABLES = {"chain": "chain", "table1": "table1", "table2": "table2"}  # sweep name -> its table
FALLBACK_TABLES = ("chain", "explore", "table2", "curves")  # else the first that finds runs it reads


def sweep_summary(
    uri: str, parent_id: str, sweep_name: str | None, out: Path, experiment: str = "hx", log: bool = True
) -> str | None:
    """The table ``hx-report`` prints for the sweep whose parent run is ``parent_id``: the sweep's own
    (``paper=chain`` -> ``hx-report chain``, table1, table2), else the first of chain, explore,
    table2, curves that finds runs it reads. Printed, written under ``out/<name>`` and (``log``) logged
    on the parent run under ``report/<name>``, as ``hx-report <name> --parent ID`` does; the command's
    name, or None when no table reads the sweep's runs."""
    commands = {"table1": cmd_table1, "table2": cmd_table2, "chain": cmd_chain, "explore": cmd_explore,
                "curves": cmd_curves}
    names = [SWEEP_TABLES[sweep_name]] if sweep_name in SWEEP_TABLES else list(FALLBACK_TABLES)
    for name in names:
        args = argparse.Namespace(uri=uri, experiment=experiment, parent=parent_id, sweep=None, scale=None, env=None,
                                  by=None, out=str(Path(out) / name), no_log=not log)
        try:
            commands[name](args)
        except NoRuns:
            continue
        return name
    return None


def _setting_key(text: str) -> list[str]:
    try:
        return settings.check_by([text]) or []
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def parser() -> argparse.ArgumentParser:
    doc = __doc__.replace("``", "")
    top = argparse.ArgumentParser(
        prog="hx-report",
        description=doc.split("\n\n")[0][len("hx-report: ") :],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="\n\n".join(doc.split("\n\n")[1:]),
    )
    sub = top.add_subparsers(dest="command", required=True)
    helps = {
        "table1": "Table 1: SAC hyper-parameters per method (from configs; from runs with --parent/--sweep)",
        "table2": "Table 2: HalfCheetah return after transfer, beside the published values",
        "chain": "episodes to full coverage of the chain per method",
        "curves": "coverage and return curves (mean +- std over seeds) of one sweep, a curve per method and setting",
        "explore": "final count per env, method and setting of pure-exploration runs (mean +- std, IQM; its 95% CI "
        "from 5 seeds) and a performance profile",
    }
    for name, command in (("table1", cmd_table1), ("table2", cmd_table2), ("chain", cmd_chain), ("curves", cmd_curves),
                          ("explore", cmd_explore)):
        p = sub.add_parser(name, help=helps[name].replace("%", "%%"), description=helps[name])  # help is %-formatted
        p.add_argument("--uri", help="MLflow tracking URI (default: $MLFLOW_TRACKING_URI, else ./mlflow.db)")
        p.add_argument("--experiment", default="hx", help="MLflow experiment (tracking.experiment; default hx)")
        p.add_argument("--parent", metavar="RUN_ID", help="a sweep's parent run: read its children")
        p.add_argument(
            "--sweep", metavar="NAME", help="read the newest sweep of this name (chain, table1, table2, sweep)"
        )
        p.add_argument("--out", metavar="DIR", help=f"where to write the files (default reports/{name})")
        p.add_argument("--no-log", action="store_true", help="do not log the files on the sweep's parent run")
        p.add_argument("--scale", help="only the runs of this scale (smoke, small, paper; the tag scale)")
        if name == "explore":
            p.add_argument("--env", help="only this env's runs")
        if name in ("explore", "curves"):
            p.add_argument("--by", metavar="KEY", action="append", type=_setting_key,
                           help="group a method's runs by this setting (an override key such as reward.space, a "
                           "param or a tag; repeat or comma-separate for several) and pool the others as seeds, "
                           "saying so (default: every setting that differs among a method's runs)")
        p.set_defaults(func=command)
    from hx.analysis.lr_search import add_parser as add_lr  # its own options: an Optuna storage, not runs

    add_lr(sub)
    from hx.analysis.claims_report import add_parser as add_claims  # the registry's claims, from exports or a store

    add_claims(sub)
    return top


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if getattr(args, "by", None):  # --by a --by b,c: each a list (_setting_key)
        args.by = [key for keys in args.by for key in keys]
    try:
        args.func(args)
    except NoRuns as err:
        print(f"hx-report: {err}", file=sys.stderr)
        return 1
    except settings.UnknownSetting as err:  # a --by no run has
        print(f"hx-report: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
