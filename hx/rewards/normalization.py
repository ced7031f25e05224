"""Scale-free intrinsic rewards: divide by a running standard deviation of their discounted return.

An intrinsic reward's units are arbitrary (a variance in env units on Acrobot is about 1e-3 per step,
the generator's spread 0.2-1), while SAC's entropy weight is fixed (Table 1: alpha = 0.02). Compared
at one alpha, two methods then differ in how much of their objective is exploration, not in how well
their models explore. Pathak et al.'s code for Disagreement (exploration-by-disagreement,
``cppo_agent.py``, with ``normrew`` on by default) and Burda et al.'s for RND remove the units the
same way:

1. each stream of rewards (one env, or one imagined actor) keeps its discounted sum
   ``R_t = gamma * R_(t-1) + r_t`` (their ``RewardForwardFilter``; it never resets);
2. the running mean and variance of all those sums are kept (their ``RunningMeanStd``, the batch
   moments merged with Chan et al.'s parallel formula, starting from mean 0, variance 1 and a count
   of 1e-4);
3. the rewards the learner sees are ``r_t / sqrt(var)``.

:class:`RewardNorm` is the option (``policy.reward_norm``, conf/policy/reward_norm): ``none`` (the
default, the published procedure) or ``return_std``; :class:`ReturnNormalizer` is the running state a
policy keeps for the whole run and saves with its checkpoint. docs/fidelity.md has the ledger row.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from hx.core.params import Settings
from hx.rewards.contracts import RewardNormContract

#: The running moments' starting count (Pathak's and Burda's ``RunningMeanStd(epsilon=1e-4)``): the
#: first batch decides them almost alone, and a variance is defined before any data.
START_COUNT = 1e-4


@dataclass
class RewardNorm(Settings, RewardNormContract):
    """How a policy scales its intrinsic reward before its learner sees it (module docstring).

    Attributes:
        kind: ``none`` (rewards as the reward gives them) or ``return_std`` (divided by the running
            standard deviation of their discounted return).
        gamma: the discount of that return (Pathak et al.: 0.99, their intrinsic gamma).

    Its rules are its contract's (:class:`hx.rewards.contracts.RewardNormContract`).
    """

    kind: str = "none"
    gamma: float = 0.99

    def make(self) -> ReturnNormalizer | None:
        """The running normalizer this setting asks for; None for ``kind=none``."""
        return ReturnNormalizer(self.gamma) if self.kind == "return_std" else None


def discounted_returns(rewards: torch.Tensor, gamma: float) -> torch.Tensor:
    """(N,) ``R_t = gamma * R_(t-1) + r_t`` of one stream of (N,) rewards, in order."""
    values = rewards.detach().to(torch.float64).reshape(-1).cpu().tolist()
    out, running = [], 0.0
    for r in values:  # a scan over one stream's steps, not over members
        running = gamma * running + r
        out.append(running)
    return torch.tensor(out, dtype=torch.float64)


class ReturnNormalizer:
    """The running state of ``return_std``: per-stream discounted sums and their moments.

    Args:
        gamma: discount of the per-stream return.
    """

    def __init__(self, gamma: float = 0.99) -> None:
        self.gamma = float(gamma)
        self.returns: torch.Tensor | None = None  # (n,) float64, one per stream
        self.mean, self.var, self.count = 0.0, 1.0, START_COUNT

    @property
    def observed(self) -> bool:
        """Whether any value has entered the moments yet."""
        return self.count > START_COUNT

    def _merge(self, values: torch.Tensor) -> None:
        """Merge the moments of ``values`` (k,) into the running ones (Chan et al.)."""
        values = values.detach().to(torch.float64).reshape(-1)
        k = values.numel()
        if k == 0:
            return
        batch_mean, batch_var = float(values.mean()), float(values.var(unbiased=False))
        delta, total = batch_mean - self.mean, self.count + k
        m2 = self.var * self.count + batch_var * k + delta * delta * self.count * k / total
        self.mean, self.var, self.count = self.mean + delta * k / total, m2 / total, total

    def observe_stream(self, rewards: torch.Tensor) -> None:
        """Advance each stream's discounted return by this step's (n,) rewards and merge the returns.

        A batch of another size than the last starts fresh streams (their returns at 0)."""
        step = rewards.detach().to(torch.float64).reshape(-1).cpu()  # (n,)
        if self.returns is None or self.returns.shape != step.shape:
            self.returns = torch.zeros_like(step)
        self.returns = self.returns * self.gamma + step
        self._merge(self.returns)

    def observe_values(self, values: torch.Tensor) -> None:
        """Merge (k,) returns that are already whole (a one-step objective has no stream to carry)."""
        self._merge(values.cpu())

    def divisor(self) -> float:
        """``sqrt(var)`` of the returns seen so far (1 before any), what rewards are divided by."""
        return max(self.var, 1e-16) ** 0.5

    def get_state(self) -> dict[str, Any]:
        return {"gamma": self.gamma, "mean": self.mean, "var": self.var, "count": self.count,
                "returns": None if self.returns is None else self.returns.clone()}

    def set_state(self, state: Mapping[str, Any]) -> None:
        self.gamma = float(state["gamma"])
        self.mean, self.var, self.count = float(state["mean"]), float(state["var"]), float(state["count"])
        self.returns = None if state["returns"] is None else state["returns"].clone()
