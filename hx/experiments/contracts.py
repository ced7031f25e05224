"""The contracts of the experiments: what each experiment class declares for start-up validation (its
keys' rules, the store run it reuses, whether it trains a task agent, its checks across the config),
without torch, Stable-Baselines3 or MLflow.

Each experiment class (``experiment._target_``: the family's explore loop, or the transfer) inherits
its contract from here (``Transfer(TransferContract)``), and validation reads the contract alone
(hx.core.contracts): a refused experiment prints before torch is imported. The bases,
:class:`hx.experiments.base.Experiment`, :class:`hx.experiments.base.Steps` and
:class:`hx.experiments.explore.Explore`, import no torch themselves. What a job counts
(``env_steps``) and its loop (``run``) stay with the implementation.
"""
from __future__ import annotations

import importlib.util
from collections.abc import Mapping
from typing import ClassVar

from omegaconf import DictConfig

from hx.core.config import is_set, values
from hx.core.contracts import declared
from hx.core.params import AnyOf, Declared, Flag, Int, OneOf, Rule, Text, refuse
from hx.experiments.base import Steps
from hx.experiments.explore import Explore
from hx.sb3.sac_settings import SACSettings

#: what transfer.total_steps counts: every env step, or the task stage's (hx.experiments.transfer)
BUDGETS = ("total", "task")
MOVIEPY_HINT = (
    "pip install 'hx[video]' (moviepy, which gymnasium's RecordVideo encodes with; `make install` includes it)"
)


class VideosContract(Declared):
    """The rules of ``experiment.video`` and ``.video_length`` (:class:`hx.experiments.video.Videos`)."""

    GROUP = "experiment"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"video": Flag(), "video_length": Int(0)}

    @classmethod
    def check_env(cls, env: str, env_cls: type | None) -> None:
        """Refuse ``experiment.video=true`` on an env that cannot render images, or without moviepy."""
        modes = list(getattr(env_cls, "metadata", {}).get("render_modes", []))
        if "rgb_array" not in modes:
            refuse("experiment.video", True, f"env={env} cannot render images (its render modes: {modes or 'none'}); "
                   "videos need an env that renders rgb_array: acrobot (the base install "
                   "renders it), or halfcheetah, antmaze, hand_block (with their "
                   "extras); or experiment.video=false")
        if importlib.util.find_spec("moviepy") is None:
            refuse("experiment.video", True,
                   f"recording needs the Python package moviepy, which is not installed: {MOVIEPY_HINT}")


class ExploreDiscreteContract(Explore):
    """``experiment=explore`` on a finite env (:class:`hx.experiments.explore_discrete.ExploreDiscrete`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.experiments.explore_discrete.ExploreDiscrete"

    @classmethod
    def check(cls, cfg: DictConfig) -> None:
        from hx.envs import env_class  # importing hx.envs registers the hx/ envs
        from hx.envs.finite import FiniteEnv

        super().check(cfg)
        env_cls = env_class(cfg.env.id)
        if not (isinstance(env_cls, type) and issubclass(env_cls, FiniteEnv)):
            refuse("env.id", cfg.env.id, f"env={cfg.env.name} is a discrete env (family: discrete), so its class must "
                   "be a finite env (a subclass of hx.envs.finite.FiniteEnv)")


class ExploreContinuousContract(Explore):
    """``experiment=explore`` on a continuous env (:class:`hx.experiments.explore_continuous.ExploreContinuous`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.experiments.explore_continuous.ExploreContinuous"

    @classmethod
    def check(cls, cfg: DictConfig) -> None:
        super().check(cfg)
        cls.check_steps(cfg)


class TransferStageContract(Declared):
    """The keys of ``transfer.*``, the task stage; ``transfer.agent`` is a SAC set (SACSettings)."""

    GROUP = "transfer"
    PARAMS: ClassVar[Mapping[str, Rule]] = {
        "total_steps": Int(1), "eval_every": Int(1), "eval_episodes": Int(1), "warmup_steps": Int(0),
        "warmup": Flag(), "budget": OneOf(*BUDGETS)}
    NESTED: ClassVar[Mapping[str, type[Declared]]] = {"agent": SACSettings}


class TransferContract(Steps):
    """``experiment=transfer`` (:class:`hx.experiments.transfer.Transfer`)."""

    IMPLEMENTATION: ClassVar[str] = "hx.experiments.transfer.Transfer"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"explore_run_id": AnyOf(OneOf(None), Text())}
    reused_run_key = "experiment.explore_run_id"
    reused_run_artifacts = ("policy.zip", "buffer.npz")
    uses_task_agent = True

    @classmethod
    def check(cls, cfg: DictConfig) -> None:
        super().check(cfg)
        if is_set(cfg.policy):  # the env's actions: the task agent's own check (validation, before this)
            policy = cfg.policy.get("name")
            if not getattr(declared(str(cfg.policy._target_)), "transferable", False):
                refuse("policy", policy, "experiment=transfer needs an "
                                         "exploration policy with weights to transfer, and policy="
                                         f"{policy} has none; use experiment=explore for pure exploration, "
                                         "or method=sac for the baseline")
            cls.check_steps(cfg)
            cls.check_budget(cfg)
        TransferStageContract.check_params(values(cfg.transfer))

    @classmethod
    def check_budget(cls, cfg: DictConfig) -> None:
        """Refuse a ``transfer.total_steps`` that exploration and warm-up would use up, before either
        runs (a reused exploration run's length is known only from its buffer: checked when read)."""
        tr = cfg.transfer
        explored = 0 if cfg.experiment.explore_run_id or tr.budget == "task" else int(cfg.experiment.steps)
        warmed = int(tr.warmup_steps) if tr.warmup else 0
        if int(tr.total_steps) - explored - warmed < 1:
            refuse("transfer.total_steps", tr.total_steps,
                   f"expected more than the exploration ({explored}) and warm-up ({warmed}) steps it counts: "
                   "none would be left to train")

