"""When and how long a learned part (a dynamics model, RND's predictor) is refit, and the loop of
one refit's gradient steps. Imports no torch: :class:`FitSchedule` is part of the models' and RND's
contracts (``model.fit.*``, ``reward.fit.*``; hx.models.contracts)."""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

from hx.core.params import ConfigError, Declared, Flag, Int, Num, Rule, fail

if TYPE_CHECKING:
    import torch

    from hx.models.minibatch_indices import IndexSampler


@dataclass
class FitSchedule(Declared):
    """When and how long a model is refit.

    Attributes:
        every: environment steps between refits (read by the experiment loop via ``fit_every``).
        epochs: passes over the data per refit (an epoch is ceil(N / batch_size) gradient steps);
            exactly one of ``epochs`` and ``steps`` is set.
        steps: gradient steps per refit; the minibatch streams continue across refits.
        batch_size: minibatch size.
        from_scratch: re-initialize weights and optimizer before each refit ([max]: yes, every 25
            steps, 50 epochs); False continues training.
        bootstrap: each member trains on its own resample with replacement instead of its own
            permutation of the data.
    """

    every: int = 1
    epochs: float | None = None
    steps: int | None = 10
    batch_size: int = 64
    from_scratch: bool = False
    bootstrap: bool = False

    GROUP: ClassVar[str] = "model.fit"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"every": Int(1), "epochs": Num(low=0, optional=True),
                              "steps": Int(1, optional=True), "batch_size": Int(1),
                              "from_scratch": Flag(), "bootstrap": Flag()}

    def __post_init__(self) -> None:
        self.check_params(dataclasses.asdict(self))

    @classmethod
    def check_params(cls, params: Mapping, group: str | None = None) -> None:
        """Unknown keys, exactly one of epochs and steps, then each declared rule."""
        group = cls.GROUP if group is None else group
        allowed = sorted(f.name for f in dataclasses.fields(cls))
        unknown = sorted(set(params) - set(allowed))
        if unknown:
            raise ConfigError(f"{group} has unknown keys {unknown}; allowed: {allowed}.")
        if {"epochs", "steps"} <= set(params) and (params["epochs"] is None) == (params["steps"] is None):
            fail(f"{group}.epochs / {group}.steps", (params["epochs"], params["steps"]),
                 "exactly one of them set, the other null")
        super().check_params(params, group)

    @classmethod
    def create(cls, fit: FitSchedule | Mapping | None) -> FitSchedule:
        """A FitSchedule from itself, a dict / DictConfig of its fields, or None (the defaults)."""
        if fit is None:
            return cls()
        if isinstance(fit, cls):
            return fit
        if not isinstance(fit, Mapping):
            raise ValueError(f"fit must be a FitSchedule or a mapping, got {type(fit).__name__}")
        kwargs = dict(fit)
        if "epochs" in kwargs and "steps" not in kwargs:
            kwargs["steps"] = None  # giving epochs alone means epoch mode
        cls.check_params({**{f.name: f.default for f in dataclasses.fields(cls)}, **kwargs})
        return cls(**kwargs)

    def run(self, sampler: IndexSampler, n: int,
            step: Callable[[torch.Tensor], dict[str, torch.Tensor]]) -> dict[str, float]:
        """The gradient steps of one refit on ``n`` rows: ``step(idx)`` on each minibatch that
        ``sampler`` draws ((S, b) indices), ``steps`` of them or ``epochs`` passes (a fresh pass
        then starts now; else the streams continue across refits).

        Returns:
            The mean of each value ``step`` returned over the refit's steps, and ``"steps"``.
        """
        sampler.set_size(n, restart=self.epochs is not None)
        if self.epochs is not None:
            steps = math.ceil(self.epochs * sampler.steps_per_pass())
        elif self.steps is not None:
            steps = self.steps
        else:
            raise ValueError("a fit schedule sets steps or epochs")
        sums: dict[str, torch.Tensor] = {}
        for _ in range(steps):
            for k, v in step(sampler.next()).items():
                sums[k] = sums[k] + v if k in sums else v
        stats = {k: float(v) / steps for k, v in sums.items()}
        stats["steps"] = float(steps)
        return stats


class Refitted:
    """What a learned part refit on a :class:`FitSchedule` shares (the dynamics models, RND): the
    env steps between refits, and its optimizer, built on first use by ``_make_optimizer`` (and
    again after ``_optimizer`` is reset to None, as a from-scratch refit does)."""

    schedule: FitSchedule
    _optimizer: torch.optim.Optimizer | None

    @property
    def fit_every(self) -> int:
        """Environment steps between refits."""
        return self.schedule.every

    @property
    def optimizer(self) -> torch.optim.Optimizer:
        if self._optimizer is None:
            self._optimizer = self._make_optimizer()
        return self._optimizer

    def _make_optimizer(self) -> torch.optim.Optimizer:
        raise NotImplementedError
