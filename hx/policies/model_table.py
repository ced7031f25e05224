"""Tabulate sampled models on every (state, action) of a finite discrete environment.

On an environment with a finite set of S valid observations (the chain's one-hots) every state a
rollout can reach is one of them, once each predicted next observation is snapped to its nearest
valid observation. So the models can be queried ONCE per real step, on all S x A inputs in one
batched call, and the tree search then runs on the resulting table: exact, not an approximation,
for rollouts that snap to valid observations, and far cheaper than querying the models at every
node and rollout step. :class:`TablePlanner` is the policy that does so: the base of the planners of
finite envs that plan in the models (MCTS).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import torch

from hx.envs.finite import one_hot_actions
from hx.models.prediction import Prediction
from hx.policies.contracts import TablePlannerContract
from hx.policies.finite import FinitePolicy


class PredictsBatch(Protocol):
    """Anything with ``predict(obs (B, do), act (B, da)) -> Prediction`` (an ensemble, a sample)."""

    def predict(self, obs: torch.Tensor, act: torch.Tensor) -> Prediction: ...


@dataclass
class ModelTable:
    """The models' view of a discrete environment.

    Attributes:
        next_state: (S, A) long, index of the predicted next observation per (state, action).
        reward: (S, A) float, intrinsic reward per (state, action).
    """

    next_state: torch.Tensor
    reward: torch.Tensor

    def __post_init__(self) -> None:
        if self.next_state.dim() != 2:
            raise ValueError(f"next_state must be (S, A), got shape {tuple(self.next_state.shape)}")
        if self.reward.shape != self.next_state.shape:
            raise ValueError(
                f"reward shape {tuple(self.reward.shape)} != next_state shape {tuple(self.next_state.shape)}"
            )
        if self.next_state.dtype != torch.long:
            raise ValueError(f"next_state must be a LongTensor, got dtype {self.next_state.dtype}")
        n_states = self.next_state.shape[0]
        if self.next_state.numel() and (self.next_state.min() < 0 or self.next_state.max() >= n_states):
            raise ValueError(f"next_state entries must lie in [0, {n_states})")

    @property
    def n_states(self) -> int:
        return self.next_state.shape[0]

    @property
    def n_actions(self) -> int:
        return self.next_state.shape[1]


def nearest_rows(points: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
    """Index of the nearest row of ``rows`` (S, d) to each point (B, d), by squared distance.

    Uses the Gram-matrix form ``|p|^2 - 2 p.r + |r|^2`` (one matmul, no (B, S, d) tensor).

    Returns:
        (B,) long.
    """
    sq = points.square().sum(-1, keepdim=True) - 2.0 * points @ rows.T + rows.square().sum(-1)  # (B, S)
    return sq.argmin(dim=-1)


def all_inputs(observations: torch.Tensor, action_vectors: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Every (observation, action) input, row ``b = s * A + a``: ``(S*A, do)`` and ``(S*A, da)``."""
    n_states, n_actions = observations.shape[0], action_vectors.shape[0]
    obs_in = observations.repeat_interleave(n_actions, dim=0)  # (S*A, do)
    act_in = action_vectors.to(observations.device).repeat(n_states, 1)  # (S*A, da)
    return obs_in, act_in


@torch.no_grad()
def tabulate(
    models: PredictsBatch,
    observations: torch.Tensor,
    action_vectors: torch.Tensor,
    reward_fn: Callable[[Prediction], torch.Tensor],
) -> ModelTable:
    """Query ``models`` once on all S x A (observation, action) inputs and tabulate the result.

    Input row ``b = s * A + a`` is (observations[s], action_vectors[a]). The next state of (s, a)
    is the row of ``observations`` nearest to the member-mean of ``pred.next_obs`` at b; the
    reward is ``reward_fn(pred)[b]``.

    Args:
        models: the (sampled) ensemble, ``predict(obs (B, do), act (B, da)) -> Prediction``.
        observations: (S, do) every valid observation; row s is state s.
        action_vectors: (A, da) the model's encoding of each action (one-hot for Discrete).
        reward_fn: intrinsic reward, ``(pred) -> (B,)``; one that needs the observed next
            observation (``needs_next_obs``) cannot be tabulated.

    Returns:
        The ModelTable, on the device of ``observations``.

    Raises:
        ValueError: on mismatched shapes or a reward that needs ``next_obs``.
    """
    if getattr(reward_fn, "needs_next_obs", False):
        raise ValueError(
            f"{reward_fn!r} needs the observed next observation, which imagined transitions lack; "
            "use a reward of the predictions only (variance, jsd, jrd) with MCTS"
        )
    if observations.dim() != 2 or action_vectors.dim() != 2:
        raise ValueError(
            f"observations must be (S, do) and action_vectors (A, da), got {tuple(observations.shape)} "
            f"and {tuple(action_vectors.shape)}"
        )
    n_states, n_actions = observations.shape[0], action_vectors.shape[0]
    pred = models.predict(*all_inputs(observations, action_vectors))
    reward = reward_fn(pred)  # (S*A,)
    if reward.shape != (n_states * n_actions,):
        raise ValueError(f"reward_fn must return shape ({n_states * n_actions},), got {tuple(reward.shape)}")
    mean_next = pred.next_obs.mean(dim=0).to(observations.dtype)  # (E, S*A, do) -> (S*A, do)
    next_state = nearest_rows(mean_next, observations)  # (S*A,)
    return ModelTable(
        next_state=next_state.reshape(n_states, n_actions).to(observations.device),
        reward=reward.detach().reshape(n_states, n_actions).to(observations.device),
    )


class TablePlanner(TablePlannerContract, FinitePolicy):
    """A planner in the models' table: at every real step sample a fresh ensemble from the model,
    tabulate it on every (state, action) of the env (:func:`tabulate`), and plan there (:meth:`plan`).

    Built as :mod:`hx.policies.finite` says; without a model it can only :meth:`plan` in a given table.

    Args:
        model: the model, ``sample() -> PredictsBatch``.
        reward: the intrinsic reward, ``(pred) -> (B,)``.
        observations: (S, do) every observation of the env; row s is state s.
        action_space: the env's ``Discrete(A)``; the models read action a as a one-hot vector.
    """

    def __init__(self, *, model: Any = None, reward: Callable[[Prediction], torch.Tensor] | None = None,
                 observations: torch.Tensor | None = None, action_space: Any = None) -> None:
        self.model, self.reward = model, reward
        self.observations = observations  # (S, do)
        self.action_vectors = None  # (A, A) one-hot
        if observations is not None and action_space is not None:
            self.action_vectors = one_hot_actions(int(action_space.n), device=observations.device)

    def table(self) -> ModelTable:
        """The table of a freshly sampled ensemble."""
        if self.model is None or self.reward is None or self.observations is None or self.action_vectors is None:
            raise ValueError(f"{type(self).__name__} plans in a model's table: build it with model, reward, "
                             "observations and action_space (hx.policies.finite)")
        with torch.no_grad():
            return tabulate(self.model.sample(), self.observations, self.action_vectors, self.reward)

    def plan(self, table: ModelTable, state: int, steps_left: int) -> int:
        """The action at ``state`` by planning in ``table`` (arguments as :meth:`act`)."""
        raise NotImplementedError

    def act(self, state: int, steps_left: int) -> int:
        return int(self.plan(self.table(), state, steps_left))
