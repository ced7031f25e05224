"""Start-up validation of a composed config and building objects from config nodes.

Every check runs before any compute and fails with the key, the value and what is allowed.
"""
from __future__ import annotations

from typing import Any

from hydra.core.hydra_config import HydraConfig
from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, OmegaConf

DISCRETE_ONLY_POLICIES = {"mcts", "mcts_supplement"}


class ConfigError(ValueError):
    """A config value that cannot work, with the key, the value and what is allowed."""


def _fail(key: str, value: Any, allowed: str) -> None:
    raise ConfigError(f"{key}={value!r} is not allowed: {allowed}.")


def is_set(node: DictConfig | None) -> bool:
    """Whether a group node names something to build (model=none and reward=none do not)."""
    return node is not None and node.get("_target_") is not None


def build(node: DictConfig, **kwargs: Any) -> Any:
    """Instantiate a group node with the run-time arguments (obs_dim, device, ...) given here.

    `name` is the option's label, not a constructor argument; `_partial_` marks nodes that need
    such run-time arguments and is honoured by passing them now.
    """
    spec = OmegaConf.to_container(node, resolve=True)
    spec.pop("name", None)
    spec.pop("_partial_", None)
    return instantiate(spec, **kwargs)


ENV_KEYS = ("name", "id", "family")


def env_kwargs(env: DictConfig) -> dict[str, Any]:
    """The env node's keys that go to ``gymnasium.make(env.id, ...)``: all but name, id and family."""
    return {k: v for k, v in OmegaConf.to_container(env, resolve=True).items() if k not in ENV_KEYS}


def choices() -> dict[str, str]:
    """The option picked in each config group (method, env, model, ...), when run under Hydra."""
    if not HydraConfig.initialized():
        return {}
    return {k: v for k, v in HydraConfig.get().runtime.choices.items() if not k.startswith("hydra")}


def _positive(cfg: DictConfig, key: str, integer: bool = False, minimum: float = 0.0, strict: bool = True) -> None:
    value = OmegaConf.select(cfg, key)
    if value is None:
        return
    kind = "an integer" if integer else "a number"
    if integer and (not isinstance(value, int) or isinstance(value, bool)):
        _fail(key, value, f"expected {kind}")
    if not integer and not isinstance(value, (int, float)):
        _fail(key, value, f"expected {kind}")
    if (value <= minimum) if strict else (value < minimum):
        _fail(key, value, f"expected {kind} {'>' if strict else '>='} {minimum:g}")


def validate(cfg: DictConfig) -> None:
    """Raise ConfigError for values that cannot work; called by hx-run before any compute."""
    _positive(cfg, "seed", integer=True, minimum=0, strict=False)
    device = str(cfg.get("device", "auto"))
    if not (device in ("auto", "cpu") or device.startswith("cuda")):
        _fail("device", device, "expected auto, cpu, cuda or cuda:N")

    env = cfg.env
    if env.name == "chain":
        n = env.get("n_states")
        if not isinstance(n, int) or isinstance(n, bool) or n < 2:
            _fail("env.n_states", n, "the chain needs an integer number of states >= 2")
        _positive(cfg, "env.episode_length", integer=True)

    exp = cfg.experiment
    if exp.name == "explore" and env.family == "discrete":
        _positive(cfg, "experiment.episodes", integer=True)

    policy_name = cfg.policy.get("name")
    if policy_name in DISCRETE_ONLY_POLICIES and env.family != "discrete":
        _fail("policy", policy_name, f"{policy_name} plans over a finite state set; env={env.name} is {env.family}")
    if policy_name in DISCRETE_ONLY_POLICIES:
        for key in ("policy.iterations", "policy.rollouts"):
            _positive(cfg, key, integer=True)
        _positive(cfg, "policy.depth", integer=True)
        _positive(cfg, "policy.c", strict=False)
        if cfg.policy.backup not in ("mean", "max"):
            _fail("policy.backup", cfg.policy.backup, "expected mean or max")
        if cfg.policy.leaf not in ("rollouts", "values"):
            _fail("policy.leaf", cfg.policy.leaf, "expected rollouts or values")

    model, reward = cfg.model, cfg.reward
    if is_set(reward) and not is_set(model):
        _fail("reward", reward.name, "an intrinsic reward needs a model; pick model=ensemble|generator|max_ensemble")
    if policy_name in DISCRETE_ONLY_POLICIES and not is_set(model):
        _fail("policy", policy_name, "MCTS plans in learned models; pick a model, or method=random")
    if is_set(model):
        _positive(cfg, "model.ensemble_size", integer=True)
        _positive(cfg, "model.lr")
        _positive(cfg, "model.weight_decay", strict=False)
        hidden = model.hidden_sizes
        if not hidden or any(not isinstance(h, int) or h < 1 for h in hidden):
            _fail("model.hidden_sizes", OmegaConf.to_container(hidden), "expected a non-empty list of positive integers")
        if model.activation not in ("tanh", "relu", "swish"):
            _fail("model.activation", model.activation, "expected tanh, relu or swish")
        if model.target not in ("delta", "next_state"):
            _fail("model.target", model.target, "expected delta or next_state")
        fit = model.fit
        if (fit.epochs is None) == (fit.steps is None):
            _fail("model.fit.epochs / model.fit.steps", (fit.epochs, fit.steps), "set exactly one of them, the other null")
        _positive(cfg, "model.fit.epochs")
        _positive(cfg, "model.fit.steps", integer=True)
        _positive(cfg, "model.fit.every", integer=True)
        _positive(cfg, "model.fit.batch_size", integer=True)
        if model.name == "generator":
            _positive(cfg, "model.repulsion", strict=False)
            _positive(cfg, "model.likelihood_scale")
    if is_set(reward):
        cls = get_class(reward._target_)
        members = model.ensemble_size
        if members < getattr(cls, "min_members", 1):
            _fail(
                "model.ensemble_size",
                members,
                f"reward={reward.name} measures disagreement between members and needs at least "
                f"{cls.min_members}",
            )
        if getattr(cls, "needs_variance", False) and model.name != "max_ensemble":
            _fail("reward", reward.name, f"{reward.name} needs predictive variances; use model=max_ensemble (got model={model.name})")
