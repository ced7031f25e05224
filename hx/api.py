"""hx from Python (a notebook): run an experiment, load what it left, read its results.

    from hx import api
    run_id = api.run(["env=acrobot", "method=ours", "scale=smoke"], tracking_uri="sqlite:///mlflow.db")
    agent = api.load_policy(run_id)            # the SB3 agent; hx's envs are registered
    model = api.load_model(run_id)             # the trained dynamics model / generator / RND
    env = api.make_env(run_id)                 # the run's env, as its config.yaml builds it
    rows = api.load_runs(env="acrobot")        # one dict per run: tags, status, final_* metrics
    steps, values = api.curves(run_id, "coverage")

Every function takes ``tracking_uri`` (``uri``) as hx-run and hx-report do: given, else
``$MLFLOW_TRACKING_URI``, else ``sqlite:///<cwd>/mlflow.db``. docs/api.md says more.

:func:`run` starts ``hx-run`` in a subprocess rather than calling Hydra in the notebook's process:
``@hydra.main`` owns process-wide state (its global config singletons, the logging setup, the
working directory), and a run installs its own SIGINT/SIGTERM handlers, seeds every generator and
ends refusals with ``SystemExit``; a subprocess keeps the kernel as it was, runs exactly what the
command line runs (validation, resume, idempotent reruns), and a failure is an exception here.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections import deque
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

RUN_ID_FILE = "mlflow_run_id"  # <output dir>/hx/mlflow_run_id, written by hx.run.resume when the run opens
POLICIES = ("task_policy.zip", "policy.zip")  # a transfer's task agent first, else the exploration policy


class RunFailed(RuntimeError):
    """hx-run exited non-zero; ``returncode`` and ``output`` (its last lines) say how."""

    def __init__(self, returncode: int, output: str, command: list[str]) -> None:
        super().__init__(f"hx-run exited {returncode}: {' '.join(command)}\n{output}")
        self.returncode, self.output, self.command = returncode, output, command


def _uri(uri: str | None, cwd: str | os.PathLike | None = None) -> str:
    from hx.store.tracking import resolve_uri

    return resolve_uri(uri, Path(cwd) if cwd is not None else Path.cwd())


def run(overrides: Sequence[str], tracking_uri: str | None = None, *, run_dir: str | os.PathLike | None = None,
        multirun: bool = False, cwd: str | os.PathLike | None = None, quiet: bool = False) -> str:
    """Run ``hx-run <overrides>`` (``hx-run -m`` with ``multirun``) to its end; its MLflow run id (a
    sweep's parent run id with ``multirun``).

    Args:
        overrides: hx-run's arguments, e.g. ``["env=chain", "method=ours", "scale=smoke"]``.
        tracking_uri: the store (see the module docstring); passed to hx-run as ``tracking.uri``.
        run_dir: the output directory (``hydra.run.dir``, or ``hydra.sweep.dir`` with ``multirun``);
            default ``outputs/api/<date>_<time>`` (``multirun/api/...``) under ``cwd``. Running again
            with the same directory resumes an unfinished run and reports a finished one, as hx-run does.
        cwd: where hx-run starts (relative paths resolve there); default the current directory.
        quiet: do not print hx-run's output (it is printed line by line as it comes otherwise).

    Interrupting the call (a notebook's stop button) sends hx-run SIGTERM: it saves its checkpoint,
    and the same call with the same ``run_dir`` resumes it.

    Raises:
        RunFailed: hx-run exited non-zero (a refusal: 2; a failed run: 1); its last lines are the message.
    """
    cwd = Path(cwd) if cwd is not None else Path.cwd()
    stamp = datetime.now().strftime("%Y-%m-%d_%H-%M-%S-%f")
    out = Path(run_dir) if run_dir is not None else cwd / ("multirun" if multirun else "outputs") / "api" / stamp
    out = out if out.is_absolute() else cwd / out
    command = [sys.executable, "-m", "hx.cli", *(["-m"] if multirun else []),
               f"tracking.uri={_uri(tracking_uri, cwd)}", *overrides,
               f"hydra.{'sweep' if multirun else 'run'}.dir={out}"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    tail: deque[str] = deque(maxlen=30)
    with subprocess.Popen(command, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, bufsize=1) as proc:
        try:
            for line in proc.stdout or ():
                tail.append(line)
                if not quiet:
                    print(line, end="", flush=True)
            proc.wait()
        except KeyboardInterrupt:  # stop it as hx-run stops on SIGTERM: it saves first
            proc.terminate()
            proc.wait()
            raise
    if proc.returncode != 0:
        raise RunFailed(proc.returncode, "".join(tail).rstrip(), command)
    if multirun:
        from hx.run.sweep_parent import parent_run_id

        found = parent_run_id(out)
    else:
        path = out / "hx" / RUN_ID_FILE
        found = path.read_text().strip() if path.is_file() else None
    if not found:
        raise RunFailed(0, f"hx-run logged no run in {out} (a dry run?)", command)
    return found


# ---- what a run left ---------------------------------------------------------------------------
NO_STORE_HINT = ("pass the store as uri= (tracking_uri= for run), e.g. uri=\"sqlite:////abs/path/mlflow.db\", "
                 "or set os.environ[\"MLFLOW_TRACKING_URI\"]")


def _client(uri: str | None):
    from hx.analysis.store import connect

    return connect(uri, hint=NO_STORE_HINT)


def _download(client, run_id: str, names: Sequence[str], into: str) -> Path:
    """The first of ``names`` that run ``run_id`` logged, downloaded into ``into``."""
    logged = {a.path for a in client.list_artifacts(run_id)}
    for name in names:
        if name in logged:
            return Path(client.download_artifacts(run_id, name, into))
    raise FileNotFoundError(f"run {run_id} logged no {' or '.join(names)} (it has: {', '.join(sorted(logged))})")


def load_config(run_id: str, uri: str | None = None):
    """The run's resolved config (its ``config.yaml`` artifact) as a DictConfig."""
    from omegaconf import OmegaConf

    client = _client(uri)
    with tempfile.TemporaryDirectory() as tmp:
        return OmegaConf.load(_download(client, run_id, ["config.yaml"], tmp))


def make_env(run_id: str, uri: str | None = None, **kwargs: Any):
    """The run's env, made as the run made it (``gymnasium.make(env.id, ...)``); ``kwargs`` go to
    ``gymnasium.make`` too, e.g. ``render_mode="rgb_array"``."""
    import gymnasium as gym

    import hx.envs  # noqa: F401 - registers hx/<Name>-v0
    from hx.core.config import env_kwargs

    cfg = load_config(run_id, uri)
    return gym.make(cfg.env.id, **env_kwargs(cfg.env), **kwargs)


def load_policy(run_id: str, uri: str | None = None, device: str = "cpu"):
    """The run's trained SB3 agent: a transfer's task policy (``task_policy.zip``), else the
    exploration policy (``policy.zip``), loaded with SB3's ``SAC.load`` (:func:`hx.sb3.sac_agent.load_sac`);
    hx's envs are registered, so ``gymnasium.make("hx/...")`` works after it (or use :func:`make_env`).
    A run whose policy has no weights (MCTS on the chain, random actions) logged none: FileNotFoundError."""
    import hx.envs  # noqa: F401 - registers hx/<Name>-v0
    from hx.sb3.sac_agent import load_sac

    client = _client(uri)
    with tempfile.TemporaryDirectory() as tmp:
        return load_sac(_download(client, run_id, POLICIES, tmp), device=device)


def load_learners(run_id: str, uri: str | None = None, device: str = "cpu") -> dict[str, Any]:
    """Everything the run's ``model.pt`` holds, label -> module (``"model"``, ``"rnd"``), rebuilt from
    the config nodes it was saved with and checked to predict what the run's final networks did
    (hx.models.artifact)."""
    from hx.models.artifact import MODEL_FILE
    from hx.models.artifact import load_learners as load

    client = _client(uri)
    with tempfile.TemporaryDirectory() as tmp:
        return load(_download(client, run_id, [MODEL_FILE], tmp), device=device)


def load_model(run_id: str, uri: str | None = None, device: str = "cpu"):
    """The run's trained dynamics model (an ensemble or the generator, a ``DynamicsModel``: query it
    with ``model.sample().predict(obs, act)``), or, for a method without one (RND), its one learner.
    FileNotFoundError when the run trained nothing (method=random)."""
    learners = load_learners(run_id, uri, device)
    return learners["model"] if "model" in learners else next(iter(learners.values()))


# ---- results -----------------------------------------------------------------------------------
def filter_names() -> tuple[str, ...]:
    """The filters :func:`load_runs` takes: hx.analysis.store.find_runs's, read from its signature."""
    import inspect

    from hx.analysis import store

    return tuple(n for n in inspect.signature(store.find_runs).parameters if n not in ("client", "experiment"))


def _check_filters(given: Sequence[str]) -> None:
    """ValueError naming a filter :func:`load_runs` does not take, the nearest one and all of them."""
    import difflib

    allowed = filter_names()
    for name in given:
        if name not in allowed:
            near = difflib.get_close_matches(name, allowed, n=1, cutoff=0.5)
            hint = f"did you mean {near[0]}? " if near else ""
            raise ValueError(f"load_runs({name}=...): no filter {name!r}; {hint}the filters are "
                             f"{', '.join(allowed)} (kind: explore or transfer)")


def load_runs(uri: str | None = None, experiment: str = "hx", *, unique: bool = True,
              setting_keys: Sequence[str] | None = None, **filters: Any) -> list[dict]:
    """One dict per job run (never a sweep's parent), oldest first: ``run_id``, ``name``, ``status``,
    the tags ``method env seed scale experiment model reward policy overrides``, ``setting`` and every
    ``final_*`` metric. ``filters``: those of hx.analysis.store.find_runs (``method``, ``env``,
    ``seed``, ``kind`` = explore | transfer, ``status``, ``parent``, ``sweep``; :func:`filter_names`); a
    misspelled one is a ValueError naming them. ``unique``: one run per (method, env, seed, scale and
    every other override), the newest, as hx-report counts them.

    ``setting`` tells apart runs of one method and env that differ in a setting (an override other
    than the seed, hx.analysis.settings): ``reward.space=output``, "" where the method's runs share
    one; ``setting_keys`` names the settings instead (as hx-report's ``--by``). Group by ``env``,
    ``method`` and ``setting`` and two settings never count as two seeds:
    ``pandas.DataFrame(load_runs()).groupby(["env", "method", "setting"])``."""
    from hx.analysis import settings, store
    from hx.analysis.aggregate import group
    from hx.analysis.export import unique_runs

    _check_filters(list(filters))
    setting_keys = settings.check_by(setting_keys, "setting_keys:")
    client = _client(uri)
    runs = store.find_runs(client, experiment, **filters)
    if unique:
        runs, _ = unique_runs(runs)
    settings.check_known(runs, setting_keys, "setting_keys:")
    labels = {}
    for scoped in group(runs, settings.SCOPE).values():
        for setting, rs in settings.split(scoped, setting_keys).items():
            labels.update({r.info.run_id: setting.label for r in rs})
    rows = []
    for r in runs:
        tags = r.data.tags
        row = {"run_id": r.info.run_id, "name": r.info.run_name, "status": r.info.status}
        row.update({k: tags.get(k) for k in ("method", "env", "seed", "scale", "experiment", "model", "reward",
                                             "policy", "overrides")})
        row["setting"] = labels[r.info.run_id]
        row.update({k: v for k, v in sorted(r.data.metrics.items()) if k.startswith("final_")})
        rows.append(row)
    return rows


def curves(run_id: str, metric: str, uri: str | None = None):
    """``(steps, values)`` (numpy arrays) of one metric of a run, in step order (``coverage`` and
    ``eval/return`` at env steps, the chain's ``transitions_explored`` at episodes)."""
    from hx.analysis import store

    return store.metric_history(_client(uri), run_id, metric)
