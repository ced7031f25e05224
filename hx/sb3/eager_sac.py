"""SB3's SAC with hx's Adam (:class:`hx.core.adam.EagerAdam`) for every optimizer it builds.

SB3 builds its actor's and critics' optimizers from ``policy_kwargs["optimizer_class"]`` (torch's
Adam unless told otherwise) and the learned temperature's optimizer (``ent_coef="auto"``) from
torch's Adam directly, in ``_setup_model``. The first use of torch's Adam imports torch._dynamo
(1.5-3 s of CPU, hx.core.adam's docstring says why), which a run that never compiles does not need.
:class:`EagerSAC` computes what SB3's SAC computes, with optimizers of the same class hierarchy
(EagerAdam is a torch.optim.Adam), so it saves and loads as an SB3 model.
"""
from __future__ import annotations

from typing import Any

import torch
from stable_baselines3 import SAC

from hx.core.adam import EagerAdam


class EagerSAC(SAC):
    """:class:`stable_baselines3.SAC` whose optimizers are :class:`hx.core.adam.EagerAdam`."""

    def __init__(self, policy: Any, env: Any, **kwargs: Any) -> None:
        kwargs["policy_kwargs"] = {"optimizer_class": EagerAdam, **(kwargs.get("policy_kwargs") or {})}
        super().__init__(policy, env, **kwargs)

    def _setup_model(self) -> None:
        """SB3's set-up; a learned temperature (``ent_coef="auto"`` or ``"auto_<init>"``) gets its
        ``log_ent_coef`` and optimizer as SB3 makes them, with EagerAdam in place of torch's Adam."""
        learned = self.ent_coef if isinstance(self.ent_coef, str) and self.ent_coef.startswith("auto") else None
        if learned is not None:
            self.ent_coef = 1.0  # SB3 then builds no optimizer of its own for the temperature
        super()._setup_model()
        if learned is None:
            return
        self.ent_coef = learned
        del self.ent_coef_tensor  # SB3's fixed-temperature tensor, which a learned temperature has not
        init_value = float(learned.split("_")[1]) if "_" in learned else 1.0
        if init_value <= 0.0:
            raise ValueError(f"ent_coef={learned!r}: the initial value of ent_coef must be greater than 0")
        self.log_ent_coef = torch.log(torch.ones(1, device=self.device) * init_value).requires_grad_(True)
        self.ent_coef_optimizer = EagerAdam([self.log_ent_coef], lr=self.lr_schedule(1))
