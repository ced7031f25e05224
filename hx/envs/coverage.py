"""Exploration metrics of the chain: fractions of (state, action) pairs tried and states visited."""
from __future__ import annotations

import numpy as np


class ChainCoverage:
    """Cumulative coverage of a tabular environment with ``n_states`` x ``n_actions`` transitions.

    The counts accumulate over the whole run (all episodes); read the properties at the end of
    each episode for the per-episode curve of REFERENCE section 4. Call ``reset(state)`` with the
    state an episode starts in (the start state counts as visited once it is recorded) and
    ``update(state, action, next_state)`` after every step.

    Args:
        n_states: number of states N (>= 1).
        n_actions: number of actions A (>= 1).
    """

    def __init__(self, n_states: int, n_actions: int = 2) -> None:
        if int(n_states) < 1:
            raise ValueError(f"n_states must be an integer >= 1, got {n_states!r}")
        if int(n_actions) < 1:
            raise ValueError(f"n_actions must be an integer >= 1, got {n_actions!r}")
        self.n_states = int(n_states)
        self.n_actions = int(n_actions)
        self.transition_counts = np.zeros((self.n_states, self.n_actions), dtype=np.int64)  # (N, A)
        self.visited = np.zeros(self.n_states, dtype=bool)  # (N,)

    def _check_state(self, name: str, state: int) -> int:
        state = int(state)
        if not 0 <= state < self.n_states:
            raise ValueError(f"{name} must be in [0, {self.n_states}), got {state}")
        return state

    def reset(self, state: int) -> None:
        """Record the start state of an episode as visited."""
        self.visited[self._check_state("state", state)] = True

    def update(self, state: int, action: int, next_state: int) -> None:
        """Record one transition: the pair (state, action) is tried, both states are visited."""
        state = self._check_state("state", state)
        next_state = self._check_state("next_state", next_state)
        action = int(action)
        if not 0 <= action < self.n_actions:
            raise ValueError(f"action must be in [0, {self.n_actions}), got {action}")
        self.transition_counts[state, action] += 1
        self.visited[state] = True
        self.visited[next_state] = True

    @property
    def transitions_explored(self) -> float:
        """Fraction of the N * A (state, action) pairs tried at least once."""
        return float((self.transition_counts > 0).mean())

    @property
    def states_visited(self) -> float:
        """Fraction of the N states visited (start states included once recorded)."""
        return float(self.visited.mean())

    @property
    def complete(self) -> bool:
        """Whether every (state, action) pair has been tried."""
        return bool((self.transition_counts > 0).all())

    def metrics(self) -> dict[str, float]:
        """Both fractions, keyed for logging."""
        return {"transitions_explored": self.transitions_explored, "states_visited": self.states_visited}
