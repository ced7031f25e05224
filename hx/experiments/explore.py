"""``experiment=explore``: pure exploration, one loop per env family.

The experiment's class is the env family's (``env.explore``, set by ``conf/family/*.yaml``):
:class:`hx.experiments.explore_discrete.ExploreDiscrete` on finite envs (episodes of MCTS in the
models' table, the chain and the grid) and :class:`hx.experiments.explore_continuous.ExploreContinuous`
on continuous ones (env steps of an SB3-based policy). Both subclass :class:`Explore`, which holds
what they share: the keys of ``conf/experiment/explore.yaml`` and the need for an exploration policy.
docs/architecture.md ("How an experiment runs") tabulates family, loop class and file.
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import ClassVar

from omegaconf import DictConfig

from hx.core.config import is_set
from hx.core.params import Flag, Int, Rule, refuse
from hx.experiments.base import Steps


class Explore(Steps):
    """Base of the family loops of ``experiment=explore``.

    ``episodes`` and ``stop_when_complete`` count a finite env's run, ``steps``, ``warmup_steps``
    and ``log_every`` (:class:`~hx.experiments.base.Steps`) a continuous env's; all are checked on
    both, as the one yaml holds them all.
    """

    PARAMS: ClassVar[Mapping[str, Rule]] = {"episodes": Int(1), "stop_when_complete": Flag()}

    @classmethod
    def check(cls, cfg: DictConfig) -> None:
        super().check(cfg)
        if not is_set(cfg.policy):
            policy = cfg.policy.get("name")
            refuse("policy", policy, f"experiment=explore needs an exploration policy, and policy={policy} has "
                                     "none (method=sac, psne and rnd_bonus are baselines of experiment=transfer); "
                                     "pick an exploration policy or experiment=transfer")
