"""Start-up validation of a composed config: every check runs before any run is opened or any
compute starts, and fails with the key, the value and what is allowed."""
from __future__ import annotations

import importlib

from hydra.utils import get_class
from omegaconf import DictConfig, OmegaConf

from hx.config import ConfigError, env_kwargs, is_set
from hx.params import Declared, refuse


def _number(cfg: DictConfig, key: str, integer: bool = False, minimum: float = 0.0, strict: bool = True,
            maximum: float | None = None) -> None:
    """``key`` is a number (an integer) above ``minimum`` (and at most ``maximum``), or null."""
    value = OmegaConf.select(cfg, key)
    if value is None:
        return
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, int if integer else (int, float)):
        refuse(key, value, f"expected {kind}")
    if (value <= minimum) if strict else (value < minimum):
        refuse(key, value, f"expected {kind} {'>' if strict else '>='} {minimum:g}")
    if maximum is not None and value > maximum:
        refuse(key, value, f"expected {kind} <= {maximum:g}")


def validate(cfg: DictConfig) -> None:
    """Raise ConfigError for values that cannot work; called by hx-run before any compute."""
    _number(cfg, "seed", integer=True, minimum=0, strict=False)
    device = str(cfg.get("device", "auto"))
    if not (device in ("auto", "cpu") or device.startswith("cuda")):
        refuse("device", device, "expected auto, cpu, cuda or cuda:N")
    if cfg.get("checkpoint") is None:
        refuse("checkpoint", None, "expected a mapping with every (env steps) and keep (files)")
    _number(cfg, "checkpoint.every", integer=True, minimum=0, strict=False)
    _number(cfg, "checkpoint.keep", integer=True, minimum=1, strict=False)
    _check_tracking(cfg)
    _check_env(cfg)
    _check_diagnostics(cfg)
    try:
        _check_experiment(cfg)
        _check_policy(cfg)
        _check_model_and_reward(cfg)
    except ConfigError as err:
        raise _as_method_error(cfg, err) from None


def _as_method_error(cfg: DictConfig, err: ConfigError) -> ConfigError:
    """A group the user did not type (nor any key under it) was picked by the method or the env: say
    so in terms of the method (``env=chain method=rnd``: "method=rnd cannot run on env=chain ..."),
    not the option."""
    from hx.job import Job

    group = (err.key or "").split(".", 1)[0]
    typed = {word.split("=", 1)[0].lstrip("+~").split(".", 1)[0] for word in Job.current().overrides}
    if group not in ("policy", "model", "reward", "experiment", "task_agent") or group in typed:
        return err
    picked = cfg[group].get("name") if cfg.get(group) is not None else None
    return ConfigError(f"method={cfg.method.name} cannot run on env={cfg.env.name} (it uses {group}={picked}): {err}")


def _check_tracking(cfg: DictConfig) -> None:
    """An http(s) tracking server must answer before any compute is spent on a run it cannot log.
    One that is away (restarting, as in a sweep on a cluster) is waited for up to
    ``tracking.retry_timeout_s``, as the run's own calls would be, with a line saying so."""
    import os
    import time
    import urllib.error
    import urllib.request

    from hx.log import get as get_log

    uri = cfg.tracking.get("uri") or os.environ.get("MLFLOW_TRACKING_URI") or ""
    if not uri or uri.startswith("sqlite:") or "://" not in uri:  # a SQLite file (a bare path is one)
        _check_sqlite_path(uri)
        return
    if not uri.startswith(("http://", "https://")):
        return
    wait = cfg.tracking.get("retry_timeout_s") or 0
    if isinstance(wait, bool) or not isinstance(wait, (int, float)) or wait < 0:
        refuse("tracking.retry_timeout_s", wait, "expected a number of seconds >= 0")
    wait = float(wait)
    deadline, delay = time.monotonic() + wait, 1.0
    while True:
        try:
            with urllib.request.urlopen(f"{uri.rstrip('/')}/health", timeout=5) as response:
                response.read()
            return
        except ValueError as err:  # not a URL at all: no point waiting
            problem = err
            break
        except (urllib.error.URLError, OSError) as err:
            problem = err
            left = deadline - time.monotonic()
            if left <= 0:
                break
            if delay == 1.0:
                get_log(__name__).warning(f"[hx] no MLflow server answers at {uri} yet ({err}); waiting up to "
                                          f"{wait:.0f} s (tracking.retry_timeout_s)")
            time.sleep(min(delay, left))
            delay = min(delay * 2, 30.0)
    raise ConfigError(f"tracking.uri={uri!r} is not allowed: no MLflow server answers there ({problem}) after "
                      f"{wait:.0f} s (tracking.retry_timeout_s). Start one (`hx-server`, or `mlflow server --host "
                      "127.0.0.1 --port 5000`), or leave tracking.uri unset for the local SQLite store.")


def _check_sqlite_path(uri: str) -> None:
    """A SQLite store must be a file hx can create or write: probed by creating a scratch file in
    the nearest existing directory on its path (permission bits alone do not tell, e.g. as root)."""
    import tempfile
    from pathlib import Path

    from hx.tracking import resolve_uri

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


def _check_env(cfg: DictConfig) -> None:
    env = cfg.env
    from hx.envs import install_hint, is_installed

    for package in env.get("requires") or []:  # optional packages (hx.envs.OPTIONAL), found, not imported
        if not is_installed(package):
            raise ConfigError(install_hint(env.name, package))
    env_cls = _env_class(env.id)
    if isinstance(env_cls, type) and issubclass(env_cls, Declared):
        env_cls.check_params(env_kwargs(env))
    if env.family == "continuous" and not is_set(env.get("metric")):
        refuse("env.metric", env.get("metric"), f"env={env.name} needs a coverage metric (_target_)")


def _env_class(env_id: str):
    """The class behind a registered env id (its entry point), or None when it is not a class."""
    import gymnasium

    import hx.envs  # noqa: F401  (registers hx/ envs)

    try:
        entry = gymnasium.spec(env_id).entry_point
    except gymnasium.error.Error as err:
        raise ConfigError(f"env.id={env_id!r} is not allowed: no gymnasium env is registered under it ({err}).") from None
    if isinstance(entry, str):
        module, _, name = entry.partition(":")
        return getattr(importlib.import_module(module), name, None)
    return entry


def _check_experiment(cfg: DictConfig) -> None:
    env, exp = cfg.env, cfg.experiment
    policy = cfg.policy.get("name")
    if exp.name == "transfer":
        _check_transfer(cfg)
    elif not is_set(cfg.policy):
        refuse("policy", policy, f"experiment={exp.name} needs an exploration policy, and policy={policy} has "
                                "none (method=sac, psne and rnd_bonus are baselines of experiment=transfer); "
                                "pick an exploration policy or experiment=transfer")
    if exp.name == "explore" and env.family == "discrete":
        _number(cfg, "experiment.episodes", integer=True)
        return
    if exp.name == "transfer" and not is_set(cfg.policy):
        return  # no exploration stage
    _number(cfg, "experiment.steps", integer=True)
    _number(cfg, "experiment.warmup_steps", integer=True, strict=False)
    _number(cfg, "experiment.log_every", integer=True)
    if exp.warmup_steps >= exp.steps:
        refuse("experiment.warmup_steps", exp.warmup_steps,
              f"expected fewer random warm-up steps than experiment.steps={exp.steps}")


def _check_diagnostics(cfg: DictConfig) -> None:
    """experiment.train_log_every, .video and .video_length, by the classes that take them."""
    from hx.experiments.video import Videos
    from hx.policies.sb3_logging import TrainLog

    exp = _params(cfg.experiment)
    TrainLog.check_params(exp)
    Videos.check_params(exp)
    if exp.get("video"):
        Videos.check_env(cfg.env.name, _env_class(cfg.env.id))


def _check_transfer(cfg: DictConfig) -> None:
    env, policy = cfg.env, cfg.policy.get("name")
    if env.family != "continuous":
        refuse("experiment", "transfer", f"transfer trains an SB3 SAC task agent, which needs continuous "
                                        f"actions; env={env.name} has discrete ones")
    if policy == "random":
        refuse("policy", policy, f"experiment=transfer (the default of env={env.name}) needs an exploration "
                                "policy with weights to transfer, and a random one has none; use "
                                "experiment=explore for pure exploration, or method=sac for the baseline")
    for key in ("total_steps", "eval_every", "eval_episodes"):
        _number(cfg, f"transfer.{key}", integer=True)
    _number(cfg, "transfer.warmup_steps", integer=True, strict=False)
    explore_run = cfg.experiment.get("explore_run_id")
    if explore_run is not None and (not isinstance(explore_run, str) or not explore_run.strip()):
        refuse("experiment.explore_run_id", explore_run, "expected an MLflow run id (a string) or null")
    _check_task_agent(cfg)
    for key in ("learning_rate", "reward_scale"):
        _number(cfg, f"transfer.agent.{key}")
    _number(cfg, "transfer.agent.batch_size", integer=True)


def _declared(node: DictConfig, group: str) -> type:
    """The class a group's ``_target_`` names; it must declare its contract (hx.params.Declared)."""
    cls = get_class(node._target_)
    if not (isinstance(cls, type) and issubclass(cls, Declared)):
        refuse(f"{group}._target_", node._target_, f"a class that declares its parameters (a subclass of "
                                                    f"hx's {group} base class)")
    return cls


def _params(node: DictConfig) -> dict:
    return OmegaConf.to_container(node, resolve=True)


def _check_policy(cfg: DictConfig) -> None:
    """The policy's own declared contract: env family, model and reward it needs, its parameters."""
    env, policy = cfg.env, cfg.policy
    name = policy.get("name")
    if not is_set(policy):  # policy=none: no exploration stage (checked with the experiment)
        return
    cls = _declared(policy, "policy")
    reward_cls = get_class(cfg.reward._target_) if is_set(cfg.reward) else None
    cls.check_choices(name, family=env.family, env=env.name, model=cfg.model.name if is_set(cfg.model) else None,
                      reward=cfg.reward.name if is_set(cfg.reward) else None, reward_cls=reward_cls)
    params = _params(policy)
    cls.check_params(params)
    if "sac" in params:
        _check_sac(cfg)


def _check_task_agent(cfg: DictConfig) -> None:
    """The task agent's own declared contract (hx.task_agents): env family, reward, parameters."""
    node = cfg.get("task_agent")
    if node is None or not is_set(node):
        refuse("task_agent", None if node is None else node.get("name"), "expected one of conf/task_agent "
                                                                        "(sac, psne, rnd_bonus)")
    cls = _declared(node, "task_agent")
    cls.check_choices(node.get("name"), family=cfg.env.family, env=cfg.env.name,
                      reward=cfg.reward.get("name") if cfg.get("reward") is not None else None)
    cls.check_params(_params(node))


def _check_sac(cfg: DictConfig) -> None:
    _number(cfg, "sac.learning_rate")
    _number(cfg, "sac.batch_size", integer=True)
    _number(cfg, "sac.buffer_size", integer=True)
    _number(cfg, "sac.reward_scale")
    _number(cfg, "sac.gamma", maximum=1.0)
    _number(cfg, "sac.tau", maximum=1.0)
    alpha = cfg.sac.alpha
    if alpha != "auto" and not (isinstance(alpha, (int, float)) and not isinstance(alpha, bool) and alpha > 0):
        refuse("sac.alpha", alpha, "expected a number > 0 or auto")
    hidden = cfg.sac.hidden_sizes
    if not hidden or any(not isinstance(h, int) or isinstance(h, bool) or h < 1 for h in hidden):
        refuse("sac.hidden_sizes", OmegaConf.to_container(hidden), "expected a non-empty list of positive integers")


def _check_model_and_reward(cfg: DictConfig) -> None:
    model, reward = cfg.model, cfg.reward
    reward_cls = _declared(reward, "reward") if is_set(reward) else None
    if reward_cls is not None and reward_cls.needs_model and not is_set(model):
        refuse("reward", reward.name, "this intrinsic reward reads a dynamics model's predictions; pick "
                                     "model=ensemble|generator|max_ensemble (or reward=rnd, which needs none)")
    if is_set(model):
        model_cls = _declared(model, "model")
        model_cls.check_params(_params(model))
        model_cls.check_env(_params(model), family=cfg.env.family, env=cfg.env.name)
    if reward_cls is None:
        return
    reward_cls.check_params(_params(reward))
    if is_set(model):
        members = model.ensemble_size
        if members < reward_cls.min_members:
            refuse("model.ensemble_size", members,
                  f"reward={reward.name} measures disagreement between members and needs at least "
                  f"{reward_cls.min_members}")
        if reward_cls.needs_variance and not model_cls.probabilistic:
            refuse("reward", reward.name,
                  f"{reward.name} needs predictive variances; use model=max_ensemble (got model={model.name})")


def check_store_references(cfg: DictConfig, uri: str) -> None:
    """What the config names in the tracking store exists: ``experiment.explore_run_id`` is a run of
    the same env with the ``policy.zip`` and ``buffer.npz`` a transfer reuses. Called before the
    job's own run is opened."""
    run_id = cfg.experiment.get("explore_run_id")
    if cfg.experiment.name != "transfer" or not run_id:
        return
    from mlflow.tracking import MlflowClient

    from hx.tracking import retry_locked

    client = MlflowClient(tracking_uri=uri)
    key = "experiment.explore_run_id"
    try:
        source = retry_locked(client.get_run, run_id)
    except Exception as err:  # noqa: BLE001 - any lookup failure means the id is unusable here
        refuse(key, run_id, f"expected the id of an exploration run in the store at {uri}; there is no "
                           f"such run ({type(err).__name__})")
    if source.data.tags.get("env") != cfg.env.name:
        refuse(key, run_id, f"expected an exploration run of env={cfg.env.name}; that run explored "
                           f"env={source.data.tags.get('env')}")
    names = {a.path for a in retry_locked(client.list_artifacts, run_id)}
    missing = sorted({"policy.zip", "buffer.npz"} - names)
    if missing:
        refuse(key, run_id, f"expected a finished exploration run with policy.zip and buffer.npz; it lacks {missing}")
