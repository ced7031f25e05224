"""The Hydra sweeper of hx's searches, ``hydra/sweeper=hx_optuna`` (docs/tuning.md).

The sweep's overrides split into searches and each trial's jobs (hx.tune.plan); every job is composed
and validated before anything runs. Then, each round, every unfinished search asks for
``trials_per_batch`` trials (hx.sweeper.trials: an MLflow run under the sweep's parent run, its jobs
nested under it), and the round's jobs, every trial's, go to the configured launcher in one call
(local, joblib, submitit, ray). Each job returns its final exploration metric; the trial's objective
(hx.tune.score) goes to Optuna and to the trial's run. A search stops at ``n_trials`` COMPLETE trials;
rerunning the command reopens it and adds the missing ones.
"""
from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from hydra.plugins.launcher import Launcher
from hydra.plugins.sweeper import Sweeper
from hydra.types import HydraContext
from omegaconf import DictConfig, OmegaConf

from hx.core.params import ConfigError, Int, Num, OneOf, fail
from hx.run import sweep_parent
from hx.store import tracking
from hx.sweeper.trials import Pending, Search, Trials, child_dir, job_value
from hx.tune.plan import Plan, SearchSpec, key_of, make_plan, merge, path_value
from hx.tune.score import check_normalize
from hx.tune.space import Bound, format_value, parse_space

CHECKS = {"n_trials": Int(0), "trials_per_batch": Int(1), "max_failures": Int(1), "n_startup_trials": Int(0),
          "sampler_seed": Int(0), "direction": OneOf("maximize", "minimize"), "sampler": OneOf("tpe", "random"),
          "heartbeat_interval": Num(low=0, integer=True, optional=True), "grace_period": Int(1)}



def _plain(value: Any) -> Any:
    """A config node as plain containers (resolved); any other value as it is."""
    return OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value


def search_name(template: str, sweep: str, labels: dict[str, str]) -> str:
    """A search's name in Optuna's storage: ``hydra.sweeper.study_name`` with its fields filled in,
    ``{sweep}`` (experiment.sweep), ``{search}`` (the search_by values joined by ``-``) and each
    search_by key (``{method}``); ``{study}``, the field's name in configs written before searches were
    called so, is ``{search}``."""
    fields = {"sweep": sweep, "search": "-".join(labels.values()), **labels}
    try:
        return template.format_map({"study": fields["search"], **fields})
    except (KeyError, IndexError, ValueError) as err:
        raise ConfigError(f"hydra.sweeper.study_name={template!r} is not allowed: {err!r}; its fields "
                          f"are {', '.join('{' + k + '}' for k in fields)}.") from None


class OptunaSweeper(Sweeper):
    """Optuna searches over hx jobs; Hydra instantiates it from ``conf/hydra/sweeper/hx_optuna.yaml``
    through ``hydra_plugins.hx_tune`` (Hydra builds plugins from that namespace only)."""

    def __init__(self, n_trials: int, search: Any, params: Any = None, search_by: Any = ("method",),
                 study_name: str = "{sweep}-{search}", storage: str | None = None, direction: str = "maximize",
                 sampler: str = "tpe", sampler_seed: int = 0, n_startup_trials: int = 5, normalize: str = "gap",
                 baseline: Any = ("method=random",), trials_per_batch: int = 1, max_failures: int = 3,
                 heartbeat_interval: int | None = 60, grace_period: int = 600, study_by: Any = None) -> None:
        plain = _plain
        self.n_trials, self.search, self.params = n_trials, plain(search) or {}, plain(params) or {}
        self.search_by, self.study_name, self.storage = list(plain(search_by)), study_name, storage
        self.direction, self.sampler, self.sampler_seed = direction, sampler, sampler_seed
        self.n_startup_trials, self.normalize, self.baseline = n_startup_trials, normalize, list(plain(baseline) or [])
        self.trials_per_batch, self.max_failures = trials_per_batch, max_failures
        self.heartbeat_interval, self.grace_period = heartbeat_interval, grace_period
        self.hydra_context: HydraContext | None = None
        self.config: DictConfig | None = None
        self.launcher: Launcher | None = None
        self.job_idx = 0
        self.renamed = {"study_by": "search_by"} if study_by is not None else {}  # refused in the sweep

    def _setup(self) -> tuple[HydraContext, DictConfig, Launcher]:
        """What :meth:`setup` was handed (Hydra calls it before :meth:`sweep`)."""
        if self.hydra_context is None or self.config is None or self.launcher is None:
            raise RuntimeError("the sweeper's setup() was not called")
        return self.hydra_context, self.config, self.launcher

    def setup(self, *, hydra_context: HydraContext, task_function: Any, config: DictConfig) -> None:
        from hydra.core.plugins import Plugins

        self.hydra_context, self.config = hydra_context, config
        self.launcher = Plugins.instance().instantiate_launcher(
            hydra_context=hydra_context, task_function=task_function, config=config)

    # -- the sweep --------------------------------------------------------------------------------

    def sweep(self, arguments: list[str]) -> Any:
        try:
            return self._sweep(arguments)
        except ConfigError as err:
            self._end_parent("FAILED")
            print(f"hx-run: invalid configuration\n{err}", file=sys.stderr)
            raise SystemExit(2) from None
        except (KeyboardInterrupt, SystemExit):
            self._end_parent("KILLED")
            raise
        except BaseException:
            self._end_parent("FAILED")
            raise

    def _sweep(self, arguments: list[str]) -> None:
        from hydra.core.override_parser.overrides_parser import OverridesParser

        for old, new in self.renamed.items():
            raise ConfigError(f"hydra.sweeper.{old} is not a key of hx_optuna: it is hydra.sweeper.{new} now "
                              "(one search per value of these keys); rename it.")
        for key, rule in CHECKS.items():
            if not rule.ok(getattr(self, key)):
                fail(f"hydra.sweeper.{key}", getattr(self, key), rule.expected)
        bounds = parse_space(self.search)
        check_normalize(self.normalize, self.baseline)
        context, cfg, _ = self._setup()
        self.sweep_dir = Path(cfg.hydra.sweep.dir)
        self.sweep_dir.mkdir(parents=True, exist_ok=True)
        OmegaConf.save(cfg, self.sweep_dir / "multirun.yaml")
        parser = OverridesParser.create(config_loader=context.config_loader)
        overrides = parser.parse_overrides([f"{k}={v}" for k, v in self.params.items()] + list(arguments))
        plan = make_plan(overrides, self.search_by, cfg)
        given = {key_of(o) for o in [*plan.fixed, *plan.across]} | {
            key_of(o) for s in plan.searches for o in s.overrides
        }
        for bound in bounds:
            if bound.key in given:
                raise ConfigError(f"{bound.key} is searched (hydra.sweeper.search.{bound.name or bound.key}), so it "
                                  "cannot be given as well: drop the override, or the search entry.")
        searches = [self._prepare(spec, plan, bounds) for spec in plan.searches]
        if cfg.get("dry_run"):
            return self._dry_run(plan, searches)

        from hx.tune.storage import Heartbeats, open_search, open_storage, resolve_storage

        self.uri = tracking.resolve_uri(cfg.tracking.uri, cfg.hydra.runtime.cwd)
        self.storage_url = resolve_storage(self.storage, self.uri, cfg.hydra.runtime.cwd)
        storage = open_storage(self.storage_url, self.heartbeat_interval, self.grace_period)
        for search in searches:
            settings = {**plan.settings(), "labels": search.spec.labels,
                        "search": [b.describe() for b in search.bounds], "normalize": self.normalize,
                        "baseline": self.baseline if self.normalize != "none" else []}
            search.optuna = open_search(
                storage, search.name, self.direction, self.sampler, self.sampler_seed, self.n_startup_trials, settings
            )
        print(f"[hx-tune] {len(searches)} search{'' if len(searches) == 1 else 'es'} in {self.storage_url}, "
              f"{self.n_trials} trial(s) each, {len(plan.combos)} job(s) per trial")
        self._references(searches, plan)
        heartbeats = Heartbeats(storage, self.heartbeat_interval)
        trials = Trials(
            self.uri,
            cfg.tracking.experiment,
            tracking.artifact_root(self.uri, cfg.tracking.artifact_root),
            self.storage_url,
            self.sweep_dir,
            self._parent_id(),
            self.normalize,
            heartbeats,
        )
        try:
            while self._round(searches, plan, trials):
                pass
        finally:
            heartbeats.close()
        self._summary(searches)

    def _prepare(self, spec: SearchSpec, plan: Plan, bounds: list[Bound]) -> Search:
        """Compose and validate every job of the search (before any compute); find what it searches."""
        from hx.cli.validation import validate

        context, config, _ = self._setup()
        name = search_name(self.study_name, config.experiment.get("sweep") or "sweep", spec.labels)
        present, used = {}, set()
        for combo in plan.combos:
            job_cfg = context.config_loader.load_sweep_config(
                config, [*plan.fixed, *spec.overrides, *combo.overrides]
            )
            validate(job_cfg)
            present[combo.label] = [b for b in bounds if b.present_in(job_cfg)]
            used |= {b.key for b in bounds if b.matters_for(job_cfg)}
        searched = [b for b in bounds if b.key in used]
        if not searched:
            raise ConfigError(
                f"search {name!r} ({' '.join(spec.overrides) or 'the defaults'}) has nothing to search: "
                f"none of hydra.sweeper.search's keys ({', '.join(b.key for b in bounds)}) is used by "
                "its jobs."
            )
        return Search(spec, name, searched, present)

    def _launch(self, jobs: list[list[str]]):
        results = self._setup()[2].launch(jobs, initial_job_idx=self.job_idx)
        self.job_idx += len(jobs)
        return results

    def _dry_run(self, plan: Plan, searches: list[Search]) -> None:
        for search in searches:
            print(
                f"[hx-tune] dry run: search {search.name!r}: {self.n_trials} trials x {len(plan.combos)} job(s), "
                f"searching {'; '.join(b.describe() for b in search.bounds)}; its jobs at the range's middle:"
            )
        if self.normalize != "none":
            print(f"[hx-tune] dry run: and {len(plan.combos)} reference job(s) ({' '.join(self.baseline)}) per search")
        self._launch([job for s in searches for job in s.jobs(plan, {b.key: b.midpoint() for b in s.bounds}, None)])

    # -- references, trials -----------------------------------------------------------------------

    def _references(self, searches: list[Search], plan: Plan) -> None:
        """The reference value of every job label (normalize != none): kept in each search, run once."""
        if self.normalize == "none":
            return
        wanted: dict[tuple[str, ...], list[tuple[Search, str]]] = {}
        for search in searches:
            search.references = dict(search.optuna.user_attrs.get("hx.references", {}))
            for combo in plan.combos:
                if combo.label not in search.references:
                    job = tuple(merge([*plan.fixed, *search.spec.overrides, *combo.overrides], self.baseline))
                    wanted.setdefault(job, []).append((search, combo.label))
        if not wanted:
            return
        directory = child_dir(self.sweep_dir / "reference", self._parent_id())
        print(f"[hx-tune] {len(wanted)} reference job(s) ({' '.join(self.baseline)}) for normalize={self.normalize}")
        where = f"hydra.sweep.dir={path_value(str(directory))}"
        results = self._launch([[*job, where] for job in wanted])
        for (job, users), result in zip(wanted.items(), results, strict=True):
            value = job_value(result)
            if value is None or (self.normalize == "ratio" and value <= 0):
                raise RuntimeError(
                    f"the reference job `{' '.join(job)}` {'failed' if value is None else 'covered nothing'} "
                    f"(its output: {directory}); normalize={self.normalize} needs its value"
                )
            for search, label in users:
                search.references[label] = value
        for search in searches:
            search.optuna.set_user_attr("hx.references", search.references)

    def _round(self, searches: list[Search], plan: Plan, trials: Trials) -> bool:
        """Ask, launch and tell one batch of trials of every unfinished search; False when none is left."""
        from hx.tune.storage import fail_stale, trial_counts

        batch: list[Pending] = []
        for search in searches:
            if search.failed >= self.max_failures:
                continue
            fail_stale(search.optuna)
            counts = trial_counts(search.optuna)
            for _ in range(min(self.n_trials - counts["COMPLETE"] - counts["RUNNING"], self.trials_per_batch)):
                batch.append(trials.start(search, plan))
        if not batch:
            return False
        try:
            results = self._launch([job for pending in batch for job in pending.jobs])
        except BaseException:  # interrupted (Ctrl-C, a preempted in-process job): run them again next time
            trials.interrupted(batch)
            raise
        start = 0
        for pending in batch:
            trials.finish(pending, plan, results[start : start + len(pending.jobs)])
            start += len(pending.jobs)
        return True

    # -- bookkeeping ------------------------------------------------------------------------------

    def _parent_id(self) -> str | None:
        return sweep_parent.parent_run_id(self.sweep_dir)

    def _end_parent(self, status: str) -> None:
        """End the sweep's parent run when the sweep stops early (Hydra then skips on_multirun_end)."""
        try:
            parent = self._parent_id() if getattr(self, "sweep_dir", None) else None
            config = self._setup()[1] if parent else None
            if config is not None and not config.get("dry_run"):
                from mlflow.tracking import MlflowClient

                uri = tracking.resolve_uri(config.tracking.uri, config.hydra.runtime.cwd)
                tracking.retry_locked(MlflowClient(tracking_uri=uri).set_terminated, parent, status=status)
        except Exception as err:  # the original error matters more
            print(f"[hx-tune] could not end the sweep's parent run: {err}", file=sys.stderr)

    def _summary(self, searches: list[Search]) -> None:
        from hx.tune.storage import trial_counts

        for search in searches:
            counts = trial_counts(search.optuna)
            line = f"[hx-tune] search {search.name}: {counts['COMPLETE']}/{self.n_trials} trials complete" + "".join(
                f", {counts[s]} {word}"
                for s, word in (("FAIL", "failed"), ("RUNNING", "running"), ("WAITING", "queued"))
                if counts[s]
            )
            if counts["COMPLETE"]:
                best = search.optuna.best_trial
                shown = ", ".join(f"{k}={format_value(v)}" for k, v in best.params.items())
                line += f"; best objective {best.value:.4g} at {shown} (trial {best.number})"
            print(line)
            if counts["RUNNING"]:
                print(
                    f"[hx-tune]   {counts['RUNNING']} trial(s) RUNNING elsewhere: another sweep on this search, or "
                    f"one killed less than grace_period={self.grace_period} s ago (rerun after that to retry it)"
                )
        print(f"[hx-tune] best values per search: hx-report lr --storage {self.storage_url}")
