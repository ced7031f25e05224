"""Start-up validation of a composed config: every check runs before any run is opened or any
compute starts, and fails with the key, the value and what is allowed.

Two stages. :func:`check_values` applies the rules on plain values (the seed, the device, the
checkpoint settings, the store, the env) and asks no option class. :func:`check_classes` then asks
each option's class (``_target_``) what it declares, through its contract: the class inherits it
from a torch-free module of its group (``hx.rewards.contracts``: ``ICM(ICMContract, IntrinsicReward)``),
which :func:`hx.core.contracts.contract_of` finds from the ``_target_`` string without importing the
class's own module. The modules of the option classes import torch and Stable-Baselines3 (about
1.2 s of CPU and more), so every refusal of either stage prints without them. A ``_target_`` that no
contracts module registers (a user's class on PYTHONPATH) is imported and asked itself: its class
inherits the group's base contract through the group's base class (``IntrinsicReward``, ``Policy``,
``DynamicsModel``, ``TaskAgent``, ``Experiment``).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import ClassVar, TypeVar

from hydra.utils import get_class
from omegaconf import DictConfig

from hx.cli.overrides import group_options
from hx.core.config import ConfigError, env_kwargs, is_set, values
from hx.core.contracts import contract_of
from hx.core.params import Declared, Int, Rule, refuse
from hx.rewards.contracts import RewardContract

D = TypeVar("D", bound=Declared)


class TopLevel(Declared):
    """The top-level keys of a job's config."""

    PARAMS: ClassVar[Mapping[str, Rule]] = {"seed": Int(0), "threads": Int(1, optional=True)}


def validate(cfg: DictConfig, overrides: Sequence[str] = ()) -> None:
    """Raise ConfigError for values that cannot work; called by hx-run before any compute.

    Args:
        cfg: the composed config.
        overrides: the job's command-line overrides: a refusal of a group none of them names (the
            method or the env picked it) is said in terms of the method.
    """
    check_values(cfg)
    check_classes(cfg, overrides)


def check_values(cfg: DictConfig) -> None:
    """The rules on the config's plain values, which no option class is asked for: the seed, the
    device, ``checkpoint.*``, the store (``tracking.*``) and the env (its packages, its parameters,
    its metric). Imports no torch unless ``device=cuda[:N]`` asks torch for the GPU."""
    from hx.core.checkpoint import Checkpoints
    from hx.run.store_checks import check_tracking

    TopLevel.check_params({"seed": cfg.get("seed"), "threads": cfg.get("threads")})
    device = str(cfg.get("device", "auto"))
    if not (device in ("auto", "cpu") or device.startswith("cuda")):
        refuse("device", device, "expected auto, cpu, cuda or cuda:N")
    if device.startswith("cuda"):
        _check_cuda(device)
    if cfg.get("checkpoint") is None:
        refuse("checkpoint", None, "expected a mapping with every (env steps) and keep (files)")
    Checkpoints.check_params(values(cfg.checkpoint))
    check_tracking(cfg)
    _check_env(cfg)


def check_classes(cfg: DictConfig, overrides: Sequence[str] = ()) -> None:
    """What each option's class declares: ``sac.*`` (:class:`hx.sb3.sac_settings.SACSettings`), the
    experiment's checks, the task agent, the policy, the model and the reward, and what each needs
    of the others. Each is asked through its contract (module docstring), so torch stays unimported
    unless a ``_target_`` with no registered contract imports it."""
    from hx.experiments.base import Experiment
    from hx.sb3.sac_settings import SACSettings

    if cfg.get("sac") is not None:  # the sac group (Table 1's rows) by its own rules, named as the user sets it
        SACSettings.check_params(values(cfg.sac))
    try:
        experiment = _declared(cfg.experiment, "experiment", Experiment)
        reward = cfg.get("reward")
        reward_cls = _declared(reward, "reward", RewardContract) if reward is not None and is_set(reward) else None
        if experiment.uses_task_agent:  # first: what the task agent needs of the env is its own rule
            _check_task_agent(cfg, reward_cls)
        experiment.check(cfg)
        _check_policy(cfg, reward_cls)
        _check_model_and_reward(cfg, reward_cls)
    except ConfigError as err:
        raise _as_method_error(cfg, err, overrides) from None


def _check_cuda(device: str) -> None:
    """``device=cuda[:N]`` needs a torch built with CUDA that sees that GPU."""
    import torch

    if not torch.cuda.is_available():
        why = "a CPU-only build" if torch.version.cuda is None else "no GPU is visible"
        refuse("device", device, f"this torch ({torch.__version__}) cannot use CUDA here ({why}); use device=auto "
                                 "(CUDA when available, else CPU) or device=cpu")
    index = device.split(":", 1)[1] if ":" in device else "0"
    if not index.isdigit() or int(index) >= torch.cuda.device_count():
        refuse("device", device, f"expected cuda or cuda:N with N < {torch.cuda.device_count()} (the GPUs visible)")


def _as_method_error(cfg: DictConfig, err: ConfigError, overrides: Sequence[str]) -> ConfigError:
    """A group the user did not type (nor any key under it) was picked by the method or the env: say
    so in terms of the method (``env=chain method=rnd``: "method=rnd cannot run on env=chain ..."),
    not the option."""
    group = (err.key or "").split(".", 1)[0]
    typed = {word.split("=", 1)[0].lstrip("+~").split(".", 1)[0] for word in overrides}
    if group not in ("policy", "model", "reward", "experiment", "task_agent") or group in typed:
        return err
    picked = cfg[group].get("name") if cfg.get(group) is not None else None
    return ConfigError(f"method={cfg.method.name} cannot run on env={cfg.env.name} (it uses {group}={picked}): {err}")


def _check_env(cfg: DictConfig) -> None:
    env = cfg.env
    from hx.envs import env_class, install_hint, is_installed

    for package in env.get("requires") or []:  # optional packages (hx.envs.OPTIONAL), found, not imported
        if not is_installed(package):
            raise ConfigError(install_hint(env.name, package))
    env_cls = env_class(env.id)
    if isinstance(env_cls, type) and issubclass(env_cls, Declared):
        env_cls.check_params(env_kwargs(env))
    if env.family == "continuous" and not is_set(env.get("metric")):
        refuse("env.metric", env.get("metric"), f"env={env.name} needs a coverage metric (_target_)")


def _declared(node: DictConfig, group: str, base: type[D]) -> type[D]:
    """The contract of the class a group's ``_target_`` names (hx.core.contracts), or, where no
    contracts module registers one, the class itself, imported; either must subclass the group's base
    contract (hx.core.params.Declared)."""
    target = str(node._target_)
    cls = contract_of(target) or _importable(f"{group}._target_", target)
    if not (isinstance(cls, type) and issubclass(cls, base)):
        refuse(f"{group}._target_", node._target_, f"a class that declares its parameters (a subclass of "
                                                    f"hx's {group} base class)")
    return cls


def _importable(key: str, target: str) -> object:
    """What ``target`` (``module.Name``) names, imported; a module that cannot be imported is refused
    with its name and the PYTHONPATH it was looked for on (a user's option whose module is not on it),
    instead of Hydra's traceback."""
    import importlib
    import os

    module, _, name = target.rpartition(".")
    try:
        found = importlib.import_module(module) if module else None
    except ModuleNotFoundError as err:
        missing = err.name or module
        if not (module == missing or module.startswith(f"{missing}.")):  # found; a module it imports is not
            refuse(key, target, f"its module {module!r} failed to import: {type(err).__name__}: {err}")
        top = missing.split(".")[0]
        where = f"PYTHONPATH={os.environ.get('PYTHONPATH') or '(unset)'}"
        why = (f"there is no module {missing!r} in the package {top!r}" if missing != top and _finds(top) else
               f"no module {missing!r} is found on the import path; put the directory that holds {top}.py (or "
               f"the package {top}/) on PYTHONPATH ({where})")
        refuse(key, target, f"its module {module!r} cannot be imported: {why}")
    except Exception as err:  # the module's own code failed (an import inside it, a syntax error)
        refuse(key, target, f"its module {module!r} failed to import: {type(err).__name__}: {err}")
    if found is None or not hasattr(found, name):
        refuse(key, target, f"expected module.ClassName, and {module or '(no module)'!r} has no {name!r}")
    return get_class(target)


def _finds(package: str) -> bool:
    from importlib.util import find_spec

    return find_spec(package) is not None


def _check_policy(cfg: DictConfig, reward_cls: type[RewardContract] | None) -> None:
    """The policy's own declared contract: env family, model and reward it needs, its parameters."""
    from hx.policies.contracts import PolicyContract

    env, policy = cfg.env, cfg.policy
    name = policy.get("name")
    if not is_set(policy):  # policy=none: no exploration stage (checked with the experiment)
        return
    cls = _declared(policy, "policy", PolicyContract)
    params = values(policy)
    cls.check_choices(name, family=env.family, env=env.name, model=cfg.model.name if is_set(cfg.model) else None,
                      reward=cfg.reward.name if is_set(cfg.reward) else None, reward_cls=reward_cls, params=params)
    cls.check_params(params)  # the SAC settings too, where the policy declares them (NESTED)


def _check_task_agent(cfg: DictConfig, reward_cls: type[RewardContract] | None) -> None:
    """The task agent's own declared contract (hx.task_agents.contracts): env family, reward, parameters."""
    from hx.task_agents.contracts import TaskAgentContract

    node = cfg.get("task_agent")
    if node is None or not is_set(node):
        refuse("task_agent", None if node is None else node.get("name"),
               f"expected one of {', '.join(group_options('task_agent'))}")
    cls = _declared(node, "task_agent", TaskAgentContract)
    reward = cfg.get("reward")
    cls.check_choices(node.get("name"), family=cfg.env.family, env=cfg.env.name,
                      reward=reward.get("name") if reward is not None else None,
                      reward_cls=reward_cls)
    cls.check_params(values(node))


def _check_model_and_reward(cfg: DictConfig, reward_cls: type[RewardContract] | None) -> None:
    """The model's parameters and env, and what the reward (its class resolved once, by validate) needs of it."""
    from hx.models.contracts import ModelContract

    model, reward = cfg.model, cfg.reward
    if reward_cls is not None and reward_cls.needs_model and not is_set(model):
        models = "|".join(o for o in group_options("model") if o != "none")
        refuse("reward", reward.name, f"this intrinsic reward reads a dynamics model's predictions; pick "
                                     f"model={models} (or a reward that needs none, such as reward=rnd)")
    if is_set(model):
        model_cls = _declared(model, "model", ModelContract)
        model_params = values(model)
        model_cls.check_params(model_params)
        model_cls.check_env(model_params, family=cfg.env.family, env=cfg.env.name)
    if reward_cls is None:
        return
    reward_cls.check_params(values(reward))
    if cfg.env.family not in reward_cls.families:
        refuse("reward", reward.name, f"reward={reward.name} {reward_cls.family_reason}, but env={cfg.env.name} is a "
                                     f"{cfg.env.family} env")
    if is_set(model):
        members = model.ensemble_size
        if members < reward_cls.min_members:
            refuse("model.ensemble_size", members,
                  f"reward={reward.name} measures disagreement between members and needs at least "
                  f"{reward_cls.min_members}")
        if reward_cls.needs_variance and not model_cls.probabilistic:
            refuse("reward", reward.name,
                  f"{reward.name} needs predictive variances; use model=max_ensemble (got model={model.name})")


