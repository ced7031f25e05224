"""Optuna's storage beside the MLflow store: the searches in it (one per method; Optuna calls each a
study), their settings, trial bookkeeping, heartbeats.

Storage: ``hydra.sweeper.storage`` (an RDB URL, or a path to a SQLite file), else ``optuna.db``
beside a SQLite MLflow store (``sqlite:///.../mlflow.db`` -> ``sqlite:///.../optuna.db``), else
``<launch directory>/optuna.db``. Only the sweeper process opens it (jobs never do), so a SQLite file
on the machine that runs ``hx-run -m`` serves Slurm and Ray sweeps too; two sweeps on one search at
once from different machines need a shared RDB (PostgreSQL).

A search is created once (``load_if_exists``) and remembers the settings that define its objective
(``hx.settings``: the fixed overrides, the envs and seeds, the search space, the normalisation);
reopening it with other settings is refused. Trials of a sweep that died without saying so (a node
lost, ``kill -9``) stay RUNNING; each trial of a live sweep records a heartbeat every
``heartbeat_interval`` s, and a trial whose heartbeat is older than ``grace_period`` s is failed and
queued again with the same values (once per trial) when a sweep next opens the search.
"""
from __future__ import annotations

import threading
from collections import Counter
from pathlib import Path
from typing import Any

from hx.core.params import ConfigError
from hx.store.tracking import resolve_uri
from hx.tune import import_optuna

STORAGE_FILE = "optuna.db"
SETTINGS_ATTR = "hx.settings"
RETRIES = 1  # times a heartbeat-stale trial is queued again with the same values


def default_storage(mlflow_uri: str, launch_dir: str | Path) -> str:
    """``optuna.db`` beside a SQLite MLflow store, else in the launch directory."""
    if mlflow_uri.startswith("sqlite:///"):
        return f"sqlite:///{Path(mlflow_uri[len('sqlite:///'):]).parent / STORAGE_FILE}"
    return f"sqlite:///{Path(launch_dir).resolve() / STORAGE_FILE}"


def resolve_storage(configured: str | None, mlflow_uri: str, launch_dir: str | Path) -> str:
    """The storage URL: ``configured`` (a relative SQLite path made absolute), else the default."""
    if configured:
        return resolve_uri(str(configured), launch_dir)
    return default_storage(mlflow_uri, launch_dir)


def open_storage(url: str, heartbeat_interval: int | None = None, grace_period: int | None = None):
    """An Optuna RDBStorage on ``url``; with ``heartbeat_interval``, stale trials are retried."""
    optuna = import_optuna()
    kwargs: dict[str, Any] = {}
    if url.startswith("sqlite:"):  # wait for another sweep's write instead of failing at once
        kwargs["engine_kwargs"] = {"connect_args": {"timeout": 60}}
        Path(url[len("sqlite:///"):]).parent.mkdir(parents=True, exist_ok=True)
    if heartbeat_interval:
        kwargs.update(heartbeat_interval=int(heartbeat_interval), grace_period=grace_period,
                      heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(RETRIES))
    return optuna.storages.RDBStorage(url, **kwargs)


def make_sampler(name: str, seed: int, n_startup_trials: int):
    optuna = import_optuna()
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    # constant_liar: trials launched together (trials_per_batch > 1) are spread apart
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=n_startup_trials, constant_liar=True)


def open_search(storage, name: str, direction: str, sampler: str, seed: int, n_startup_trials: int,
                settings: dict):
    """The search ``name`` (Optuna's study, created if missing), with its settings checked.

    The sampler's seed is ``seed`` plus the number of trials already in the search, so that a resumed
    search does not draw its first trial's values again (Optuna keeps no sampler state in the storage).
    """
    optuna = import_optuna()
    search = optuna.create_study(storage=storage, study_name=name, direction=direction, load_if_exists=True)
    if search.direction.name.lower() != direction:
        raise ConfigError(f"hydra.sweeper.direction={direction!r} is not allowed: search {name!r} in "
                          f"{storage.url} was created to {search.direction.name.lower()}.")
    check_settings(search, settings, storage.url)
    n = len(search.get_trials(deepcopy=False))
    return optuna.load_study(
        study_name=name, storage=storage, sampler=make_sampler(sampler, seed + n, n_startup_trials)
    )


def _differences(saved: dict, now: dict) -> list[str]:
    return [f"{key}: the search has {saved.get(key)!r}, now {now.get(key)!r}"
            for key in sorted(set(saved) | set(now))
            if saved.get(key) != now.get(key)]


def check_settings(search, settings: dict, where: str) -> None:
    """Record ``settings`` on a new search; refuse a search that was made with other ones."""
    saved = search.user_attrs.get(SETTINGS_ATTR)
    if saved is None:
        search.set_user_attr(SETTINGS_ATTR, settings)
        return
    differences = _differences(saved, settings)
    if differences:
        raise ConfigError(
            f"search {search.study_name!r} in {where} was made with other settings, so its trials are not "
            "comparable with this sweep's:\n  "
            + "\n  ".join(differences)
            + "\nRerun with the search's settings to resume it, or start another search with "
            "hydra.sweeper.study_name=<name>."
        )


def trial_counts(search) -> Counter:
    """Trials by state name (COMPLETE, FAIL, RUNNING, WAITING, PRUNED)."""
    return Counter(t.state.name for t in search.get_trials(deepcopy=False))


def fail_stale(search) -> None:
    """Fail (and queue again) the RUNNING trials whose heartbeat stopped (no-op without heartbeats)."""
    import_optuna().storages.fail_stale_trials(search)


def retry(search, trial) -> None:
    """Mark an interrupted trial FAIL and queue its values again, for the next sweep to run first."""
    from optuna.trial import TrialState

    search.tell(trial, state=TrialState.FAIL, skip_if_finished=True)
    search.enqueue_trial(dict(trial.params), user_attrs={"hx.retry_of": trial.number})


class Heartbeats:
    """One thread recording a heartbeat for every in-flight trial of this sweep (Optuna does so
    itself only inside ``study.optimize``; the sweeper uses ask and tell)."""

    def __init__(self, storage, interval: int | None) -> None:
        self.storage, self.interval = storage, interval
        self.trial_ids: set[int] = set()
        self.lock, self.stop = threading.Lock(), threading.Event()
        self.thread: threading.Thread | None = None

    def add(self, trial) -> None:
        if not self.interval:
            return
        self.storage.record_heartbeat(trial._trial_id)
        with self.lock:
            self.trial_ids.add(trial._trial_id)
        if self.thread is None:
            self.thread = threading.Thread(target=self._beat, name="hx-tune-heartbeat", daemon=True)
            self.thread.start()

    def discard(self, trial) -> None:
        with self.lock:
            self.trial_ids.discard(trial._trial_id)

    def _beat(self) -> None:
        while not self.stop.wait(self.interval):
            with self.lock:
                ids = list(self.trial_ids)
            for trial_id in ids:
                try:
                    self.storage.record_heartbeat(trial_id)
                except Exception:  # a missed beat only makes the trial look stale later
                    pass

    def close(self) -> None:
        self.stop.set()
