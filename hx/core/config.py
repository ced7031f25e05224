"""Building objects from config nodes, and the error type of start-up validation (hx.cli.validation)."""
from __future__ import annotations

import inspect
from typing import Any, cast

from hydra.utils import get_class, instantiate
from omegaconf import DictConfig, ListConfig, OmegaConf

from hx.core.params import ConfigError  # noqa: F401  (re-exported: validation's error type)


def is_set(node: DictConfig | None) -> bool:
    """Whether a group node names something to build (model=none and reward=none do not)."""
    return node is not None and node.get("_target_") is not None


def values(node: DictConfig | ListConfig, resolve: bool = True) -> dict[str, Any]:
    """A config node's values (resolved unless ``resolve=False``), as the declared checks
    (``check_params``) read them; the node must be a mapping."""
    container = OmegaConf.to_container(node, resolve=resolve)
    if not isinstance(container, dict):
        raise TypeError(f"expected a mapping node, got {type(container).__name__}")
    return cast(dict[str, Any], container)  # a DictConfig's keys are strings here


def build(node: DictConfig, **kwargs: Any) -> Any:
    """Instantiate a group node with the run-time arguments (obs_dim, device, ...) given here.

    `name` is the option's label, not a constructor argument; `_partial_` marks nodes that need
    such run-time arguments and is honoured by passing them now.
    """
    spec = values(node)
    spec.pop("name", None)
    spec.pop("_partial_", None)
    return instantiate(spec, **kwargs)


def build_with(node: DictConfig, **available: Any) -> Any:
    """:func:`build` passing only those of ``available`` that the target's constructor accepts.

    The run offers everything a policy might need (spaces, model, reward, device); each policy
    class declares by its signature which of them it takes.
    """
    params = inspect.signature(get_class(node._target_)).parameters
    takes_all = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    return build(node, **{k: v for k, v in available.items() if takes_all or k in params})


ENV_KEYS = ("name", "id", "entry_point", "family", "explore", "metric", "requires", "generator")


def env_kwargs(env: DictConfig) -> dict[str, Any]:
    """The env node's keys that go to ``gymnasium.make(env.id, ...)``: all but ``ENV_KEYS``.

    ``entry_point`` is the env's class (hx.envs registers ``id`` with it), ``family`` and
    ``explore`` are the env family and its explore loop (conf/family/), ``metric``
    names the env's coverage metric (built by the experiment), ``requires`` the
    optional Python packages the env needs (checked at start-up), and ``generator`` the
    generator's SVGD variant on this env (keys of ``model=generator``).
    """
    return {k: v for k, v in values(env).items() if k not in ENV_KEYS}
