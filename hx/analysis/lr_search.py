"""``hx-report lr``: the best learning rates per method, from the searches (Optuna's studies) of
``hx-run -m paper=lr_search`` (docs/tuning.md).

The storage is ``--storage``, else ``optuna.db`` beside the MLflow store (``--uri``, else
``$MLFLOW_TRACKING_URI``, else ``./mlflow.db``), as the sweep chose it. Every search the sweeper made
there is listed (``--search NAME`` picks some): its ``search_by`` values (the method), trial counts, the
best objective and the values that reached it, and the best trial's MLflow run.
"""
from __future__ import annotations

from pathlib import Path

from hx.analysis.store import NoRuns

PUBLISHED = ("published: model lr 1e-4 [supp A.1] (MAX's code 1e-3; hx's chain 1e-3), exploration SAC lr 1e-3 "
             "[supp Table 1], SAC v1 3e-4, RND predictor 1e-4 (Burda et al.)")


def storage_url(args) -> str:
    """The storage ``hx-run -m paper=lr_search`` used for the store ``args.uri`` resolves to."""
    from hx.store.tracking import resolve_uri
    from hx.tune.storage import resolve_storage

    cwd = Path.cwd()
    url = resolve_storage(args.storage, resolve_uri(args.uri, cwd), cwd)
    if url.startswith("sqlite:///") and not Path(url[len("sqlite:///"):]).is_file():
        raise NoRuns(f"no Optuna storage at {url} (no such file): run `hx-run -m paper=lr_search` first, "
                     "or pass --storage (or --uri, the MLflow store it sits beside)")
    return url


def _format(value) -> str:
    return "-" if value is None else f"{value:.3g}" if isinstance(value, float) else str(value)


def lr_table(url: str, names: list[str] | None = None):
    """A :class:`hx.analysis.table_format.Table` of the hx searches in the storage at ``url``."""
    from hx.analysis.table_format import Table
    from hx.tune import import_optuna
    from hx.tune.storage import SETTINGS_ATTR, open_storage, trial_counts

    optuna = import_optuna()
    storage = open_storage(url)
    searches = []
    for summary in optuna.get_all_study_summaries(storage, include_best_trial=False):
        if names and summary.study_name not in names:
            continue
        search = optuna.load_study(study_name=summary.study_name, storage=storage)
        if SETTINGS_ATTR in search.user_attrs:  # made by hx's sweeper
            searches.append(search)
    if not searches:
        wanted = f"named {', '.join(names)} " if names else ""
        raise NoRuns(f"no search {wanted}made by hx-run -m paper=lr_search in {url}")
    labels = sorted({k for s in searches for k in s.user_attrs[SETTINGS_ATTR].get("labels", {})})
    keys = sorted({k for s in searches for t in s.get_trials(deepcopy=False) for k in t.params})
    header = ["search", *labels, "complete", "failed", "best objective", *keys, "trial", "MLflow run"]
    rows = []
    for search in sorted(searches, key=lambda s: s.study_name):
        counts, saved = trial_counts(search), search.user_attrs[SETTINGS_ATTR]
        best = search.best_trial if counts["COMPLETE"] else None
        params = best.params if best else {}
        rows.append([search.study_name, *(saved.get("labels", {}).get(k, "-") for k in labels),
                     str(counts["COMPLETE"]), str(counts["FAIL"]), _format(best.value if best else None),
                     *(_format(params.get(k)) for k in keys), _format(best.number if best else None),
                     best.user_attrs.get("hx.mlflow_run_id", "-") if best else "-"])
    notes = [f"Optuna storage {url}; objective: mean normalised final exploration metric over each trial's jobs "
             f"(normalize={searches[0].user_attrs[SETTINGS_ATTR].get('normalize')}; docs/tuning.md)", PUBLISHED]
    return Table("lr", "Learning-rate search: the best trial of each search", header, rows, notes)


def cmd_lr(args) -> None:
    table = lr_table(storage_url(args), args.search)
    out = Path(args.out) if args.out else Path("reports") / "lr"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in (("lr.md", table.markdown()), ("lr.csv", table.csv())):
        (out / name).write_text(text)
        paths.append(str(out / name))
    print(table.text(), end="")
    print(f"[hx-report] wrote {', '.join(paths)}")


def add_parser(sub) -> None:
    """Register ``hx-report lr`` on hx-report's subcommands."""
    what = "the best learning rates per method of the lr_search searches (Optuna)"
    p = sub.add_parser("lr", help=what, description=what + ". " + __doc__.split("\n\n")[1].replace("``", ""))
    p.add_argument("--storage", metavar="URL", help="the Optuna storage (default: optuna.db beside the MLflow store)")
    p.add_argument("--uri", help="the MLflow tracking URI whose optuna.db to read (default: $MLFLOW_TRACKING_URI, "
                                 "else ./mlflow.db)")
    p.add_argument("--search", "--study", dest="search", metavar="NAME", action="append",
                   help="only this search (repeat for more; --study: Optuna's word, the same)")
    p.add_argument("--out", metavar="DIR", help="where to write lr.md and lr.csv (default reports/lr)")
    p.set_defaults(func=cmd_lr)

