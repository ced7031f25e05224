"""Exact finite-horizon planning in a tabulated model: backward induction over (S, A)."""
from __future__ import annotations

import numpy as np


def horizon_values(next_state: np.ndarray, reward: np.ndarray, horizon: int, gamma: float = 1.0) -> np.ndarray:
    """Best achievable (discounted) intrinsic return from every state, for every horizon up to `horizon`.

    ``V[h, s] = max_a reward[s, a] + gamma * V[h - 1, next_state[s, a]]``, ``V[0] = 0``: the value a
    perfect planner would find in the sampled models - what MCTS's random rollouts estimate, noisily.

    Args:
        next_state: (S, A) int, next state per (state, action).
        reward: (S, A) float, intrinsic reward per (state, action).
        horizon: the largest number of steps (>= 0).
        gamma: discount in (0, 1].

    Returns:
        (horizon + 1, S) float64; row h is the h-step value.
    """
    values = np.zeros((horizon + 1, next_state.shape[0]), dtype=np.float64)
    for h in range(1, horizon + 1):
        values[h] = (reward + gamma * values[h - 1][next_state]).max(axis=1)  # (S, A) -> (S,)
    return values
