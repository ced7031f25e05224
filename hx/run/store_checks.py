"""Start-up checks of the tracking store: the server answers (or is waited for), a SQLite file is
writable, and an earlier run a job reuses exists with what it needs. Called by hx.cli.validation and
the run lifecycle before any run is opened or any compute starts."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from hx.core.contracts import declared
from hx.core.params import ConfigError, refuse

#: The schemes of the stores MLflow opens (a database's ``dialect+driver`` counts as its dialect).
STORE_SCHEMES = ("sqlite", "http", "https", "file", "postgresql", "mysql", "mssql", "databricks")


def check_tracking(cfg: DictConfig) -> None:
    """The store's URI must have a scheme MLflow opens, and an http(s) tracking server must answer
    before any compute is spent on a run it cannot log. One that does not is waited for up to
    ``tracking.startup_wait_s`` (a few seconds by default; longer for a server that is restarting,
    as in a sweep on a cluster), with a line saying so."""
    import os
    import time
    import urllib.error
    import urllib.request

    from hx.core.console import get as get_log

    uri = cfg.tracking.get("uri") or os.environ.get("MLFLOW_TRACKING_URI") or ""
    if not uri or uri.startswith("sqlite:") or "://" not in uri:  # a SQLite file (a bare path is one)
        _check_sqlite_path(uri)
        return
    scheme = uri.split("://", 1)[0].split("+", 1)[0].lower()
    if scheme not in STORE_SCHEMES:
        import difflib

        near = difflib.get_close_matches(scheme, STORE_SCHEMES, n=1, cutoff=0.5)
        hint = f"did you mean {near[0]}://...? " if near else ""
        raise ConfigError(f"tracking.uri={uri!r} is not allowed: {scheme}:// is not a store MLflow opens; {hint}"
                          "expected sqlite:////absolute/path/mlflow.db, http(s)://host:port, postgresql://... "
                          "or file:///directory")
    if scheme not in ("http", "https"):
        return
    wait = cfg.tracking.get("startup_wait_s") or 0
    if isinstance(wait, bool) or not isinstance(wait, (int, float)) or wait < 0:
        refuse("tracking.startup_wait_s", wait, "expected a number of seconds >= 0")
    wait = float(wait)
    deadline, delay = time.monotonic() + wait, 1.0
    while True:
        try:
            with urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=5) as response:
                response.read()
            return
        except ValueError as err:  # not a URL at all: no point waiting
            problem: Exception = err
            break
        except (urllib.error.URLError, OSError) as err:
            problem = err
            left = deadline - time.monotonic()
            if left <= 0:
                break
            if delay == 1.0:
                get_log(__name__).warning(f"[hx] no MLflow server answers at {uri} yet ({err}); waiting up to "
                                          f"{wait:.0f} s (tracking.startup_wait_s)")
            time.sleep(min(delay, left))
            delay = min(delay * 2, 30.0)
    raise ConfigError(f"tracking.uri={uri!r} is not allowed: no MLflow server answers there ({problem}) after "
                      f"{wait:.0f} s (tracking.startup_wait_s). Start one (`hx-server`, or `mlflow server --host "
                      "127.0.0.1 --port 5000`), or leave tracking.uri unset for the local SQLite store.")


def _check_sqlite_path(uri: str) -> None:
    """A SQLite store must be a file hx can create or write: probed by creating a scratch file in
    the nearest existing directory on its path (permission bits alone do not tell, e.g. as root)."""
    import tempfile
    from pathlib import Path

    from hx.store.tracking import resolve_uri

    path = Path(resolve_uri(uri or None, Path.cwd())[len("sqlite:///"):])
    shown = uri or str(path)
    expected = "expected a SQLite file in a writable directory (sqlite:////absolute/path/mlflow.db) or a " \
               "tracking server's http://host:port"
    if path.is_dir():
        raise ConfigError(f"tracking.uri={shown!r} is not allowed: {path} is a directory; {expected}")
    where = path.parent
    while not where.exists() and where != where.parent:
        where = where.parent
    try:
        with tempfile.TemporaryFile(dir=where):
            pass
        if path.exists():
            with open(path, "ab"):
                pass
    except OSError as err:
        raise ConfigError(f"tracking.uri={shown!r} is not allowed: cannot write {path} "
                          f"({err.strerror or err} in {where}); {expected}") from None


def _check_same_method(cfg: DictConfig, key: str, run_id: str, tags: dict) -> None:
    """A run that reuses another's exploration is tagged (and reported) as that method: its method,
    model and reward must be the reused run's, or the tables would count one method as another."""
    groups = ("method", "model", "reward")
    theirs = {g: tags.get(g) for g in groups}
    ours = {g: cfg[g].get("name") for g in groups}
    differ = [g for g in groups if theirs[g] is not None and theirs[g] != ours[g]]
    if differ:
        shown = ", ".join(f"{g}={theirs[g]}" for g in groups)
        refuse(key, run_id, f"an exploration of the same {' and '.join(differ)}; that run explored with {shown}, this "
                           f"one is {', '.join(f'{g}={ours[g]}' for g in groups)}: add method={theirs['method']} "
                           "(and its model and reward, if overridden) to transfer from it")


def check_store_references(cfg: DictConfig, uri: str) -> None:
    """What the config names in the tracking store exists: the earlier run the experiment reuses
    (its declared ``reused_run_key``, e.g. a transfer's ``experiment.explore_run_id``) is a run of
    the same env with the artifacts it declares. Called before the job's own run is opened."""
    # what the class _target_ names declares: its contract (hx.core.contracts), or the class, loaded at run time
    experiment: Any = declared(str(cfg.experiment._target_))
    key = experiment.reused_run_key
    run_id = OmegaConf.select(cfg, key) if key else None
    if not run_id:
        return
    # A SQLite store that is not there holds no run: refused without MLflow, which would create an
    # empty store to look the run up in (and import its SQL store, about 2.5 s).
    if uri.startswith("sqlite:///") and not Path(uri[len("sqlite:///"):]).is_file():
        refuse(key, run_id, f"expected the id of an exploration run in the store at {uri}; there is no store "
                           "there (no such file)")
    from mlflow.tracking import MlflowClient

    from hx.store.tracking import retry_locked

    client = MlflowClient(tracking_uri=uri)
    try:
        source = retry_locked(client.get_run, run_id)
    except Exception as err:  # any lookup failure means the id is unusable here
        refuse(key, run_id, f"expected the id of an exploration run in the store at {uri}; there is no "
                           f"such run ({type(err).__name__})")
    if source.data.tags.get("env") != cfg.env.name:
        refuse(key, run_id, f"expected an exploration run of env={cfg.env.name}; that run explored "
                           f"env={source.data.tags.get('env')}")
    _check_same_method(cfg, key, run_id, source.data.tags)
    names = {a.path for a in retry_locked(client.list_artifacts, run_id)}
    wanted = experiment.reused_run_artifacts
    missing = sorted(set(wanted) - names)
    if missing:
        refuse(key, run_id, f"expected a finished exploration run with {' and '.join(wanted)}; it lacks {missing}")
