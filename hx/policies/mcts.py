"""Monte Carlo tree search in a tabulated model, scored by intrinsic reward [supp]; docs/methods.md section 3.

At every real step a fresh tree is grown at the current state (``iterations`` times: select with
UCB-1, expand one untried action, score the new node by ``rollouts`` random trajectories in the
MODEL TABLE, never the simulator, back the returns up), the root child with the highest value is
taken, and the tree is discarded.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from hx.core.rng_state import generator_state, set_generator_state
from hx.policies.contracts import MCTSContract, MCTSPolicyContract
from hx.policies.model_table import ModelTable, TablePlanner
from hx.policies.table_values import horizon_values


def rollout_returns(
    next_state: np.ndarray,
    reward: np.ndarray,
    start: int,
    length: int,
    n: int,
    gamma: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """Returns of ``n`` uniformly random trajectories of ``length`` steps in a table, batched.

    All n trajectories advance together: one flat-index lookup per depth step.

    Args:
        next_state: (S, A) int, next state per (state, action).
        reward: (S, A) float, reward per (state, action).
        start: the state every trajectory starts in.
        length: number of steps (>= 0).
        n: number of trajectories.
        gamma: discount; the reward of step t is weighted ``gamma ** t``.
        rng: source of the random actions.

    Returns:
        (n,) float64 discounted sums of rewards.
    """
    n_actions = next_state.shape[1]
    next_flat, reward_flat = next_state.reshape(-1), reward.reshape(-1)  # (S*A,)
    actions = rng.integers(0, n_actions, size=(length, n))  # (L, n)
    states = np.full(n, start, dtype=np.int64)  # (n,)
    returns = np.zeros(n, dtype=np.float64)  # (n,)
    discount = 1.0
    for t in range(length):
        idx = states * n_actions + actions[t]  # (n,)
        returns += discount * reward_flat[idx]
        states = next_flat[idx]
        discount *= gamma
    return returns


class _Node:
    """A tree node: a state reached at ``depth`` steps below the root by an edge with a reward.

    Its statistics are those of the EDGE into it, i.e. the Q value of (parent, action): the
    returns backed up here include ``edge_reward``.
    """

    __slots__ = ("best", "children", "count", "depth", "edge_reward", "state", "total", "untried", "visits")

    def __init__(self, state: int, depth: int, edge_reward: float, n_actions: int) -> None:
        self.state = state
        self.depth = depth
        self.edge_reward = edge_reward
        self.children: list[_Node | None] = [None] * n_actions
        self.untried = list(range(n_actions))
        self.visits = 0  # iterations that passed through this node
        self.total = 0.0  # sum of the backed-up returns (mean backup)
        self.count = 0  # number of backed-up returns (mean backup)
        self.best = -math.inf  # largest backed-up return (max backup)

    def update(self, returns: np.ndarray) -> None:
        self.visits += 1
        self.total += float(returns.sum())
        self.count += returns.size
        self.best = max(self.best, float(returns.max()))

    def value(self, backup: str) -> float:
        return self.total / self.count if backup == "mean" else self.best


def _argmax_random(values: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the largest value, ties (to round-off) broken uniformly at random."""
    best = np.nanmax(values)
    ties = np.flatnonzero(values >= best - 1e-12 * max(1.0, abs(best)))
    return int(ties[rng.integers(ties.size)]) if ties.size > 1 else int(ties[0])


class MCTS(MCTSContract):
    """UCB-1 tree search with random rollouts in a ModelTable.

    Choices (docs/methods.md section 3; the supplement fixes only 25 iterations, 10 random
    trajectories, UCB-1 and "the child with the highest value"):

    - Selection descends from the root with UCB-1, ``Q + c * sqrt(ln N_parent / N_child)``, while
      the node is fully expanded; N counts iterations. A node at the episode's end
      (``steps_left`` steps below the root) is a leaf: it is re-scored by its edge reward alone.
    - Expansion tries one untried action of the reached node, chosen uniformly at random.
    - Evaluation runs ``rollouts`` uniformly random trajectories in the table from the new node,
      of ``depth`` steps (None: to the end of the episode), never past ``steps_left`` counted from
      the root. The return of the new edge is ``r_edge + gamma * rollout_return``.
    - Backup: each node on the path receives the returns seen from its own edge
      (``r_edge + gamma * returns_below``). ``"mean"`` keeps the running mean of all of them (the
      faithful default); ``"max"`` keeps the largest (a rare novel transition is not averaged away).
    - ``leaf="values"`` scores a new node by its exact best return in the table (backward induction
      over the same horizon, :func:`~hx.policies.table_values.horizon_values`) instead of random
      rollouts: random walks rarely reach novelty 15+ states away (docs/methods.md section 3), exact
      values always do. An option beyond the supplement, whose recipe is ``leaf="rollouts"``.
    - ``normalize_q`` min-max normalizes the children's Q inside UCB to [0, 1] (all 0 when equal):
      intrinsic rewards are far below c = sqrt(2), so without it UCB is close to uniform.
    - The action is the root child with the highest value (mean or max per ``backup``), ties at
      random; unexpanded root actions (iterations < A) are not candidates.

    Args:
        iterations: tree iterations per search (>= 1).
        rollouts: random trajectories per expansion (>= 1).
        depth: rollout length in steps (>= 0), or None for rollouts to the episode's end.
        c: UCB-1 exploration constant (>= 0).
        backup: ``"mean"`` or ``"max"``.
        normalize_q: min-max normalize the children's Q values inside UCB.
        gamma: discount of the intrinsic rewards, in (0, 1].
        leaf: ``"rollouts"`` (random trajectories, the supplement) or ``"values"`` (exact).
    """

    def __init__(
        self,
        iterations: int = 25,
        rollouts: int = 10,
        depth: int | None = 10,
        c: float = math.sqrt(2.0),
        backup: str = "mean",
        normalize_q: bool = False,
        gamma: float = 1.0,
        leaf: str = "rollouts",
    ) -> None:
        self.check_params(dict(iterations=iterations, rollouts=rollouts, depth=depth, c=c, backup=backup,
                               normalize_q=normalize_q, gamma=gamma, leaf=leaf))
        self.leaf = leaf
        self.iterations = int(iterations)
        self.rollouts = int(rollouts)
        self.depth = None if depth is None else int(depth)
        self.c = float(c)
        self.backup = backup
        self.normalize_q = bool(normalize_q)
        self.gamma = float(gamma)

    def __repr__(self) -> str:
        return (
            f"MCTS(iterations={self.iterations}, rollouts={self.rollouts}, depth={self.depth}, "
            f"c={self.c:.4g}, backup={self.backup!r}, normalize_q={self.normalize_q}, gamma={self.gamma}, "
            f"leaf={self.leaf!r})"
        )

    def _select(self, node: _Node, rng: np.random.Generator) -> _Node:
        children = [ch for ch in node.children if ch is not None]  # all of them: every action is expanded here
        q = np.array([ch.value(self.backup) for ch in children])  # (A,)
        if self.normalize_q:
            span = q.max() - q.min()
            q = (q - q.min()) / span if span > 0 else np.zeros_like(q)
        visits = np.array([ch.visits for ch in children], dtype=np.float64)  # (A,)
        ucb = q + self.c * np.sqrt(math.log(node.visits) / visits)
        return children[_argmax_random(ucb, rng)]

    def search_values(
        self, table: ModelTable, root: int, steps_left: int, rng: np.random.Generator
    ) -> np.ndarray:
        """Grow a fresh tree at ``root`` and return the value of each root action.

        Args:
            table: the models' tabulated transitions and intrinsic rewards.
            root: the current state index.
            steps_left: real steps left in the episode, including this one (>= 1).
            rng: source of all randomness (expansion order, rollouts, ties).

        Returns:
            (A,) float64 values of the root's children (NaN for an action never expanded).
        """
        n_states, n_actions = table.n_states, table.n_actions
        if not 0 <= int(root) < n_states:
            raise ValueError(f"MCTS: root must be a state in [0, {n_states}), got {root!r}")
        if int(steps_left) < 1:
            raise ValueError(f"MCTS: steps_left must be >= 1, got {steps_left!r}")
        steps_left = int(steps_left)
        next_state = table.next_state.detach().cpu().numpy()  # (S, A)
        reward = table.reward.detach().cpu().double().numpy()  # (S, A)

        values = horizon_values(next_state, reward, steps_left, self.gamma) if self.leaf == "values" else None
        root_node = _Node(int(root), 0, 0.0, n_actions)
        for _ in range(self.iterations):
            node, path = root_node, [root_node]
            while node.depth < steps_left and not node.untried:
                node = self._select(node, rng)
                path.append(node)
            if node.depth < steps_left:  # expand one untried action
                action = node.untried.pop(int(rng.integers(len(node.untried))))
                child = _Node(
                    int(next_state[node.state, action]),
                    node.depth + 1,
                    float(reward[node.state, action]),
                    n_actions,
                )
                node.children[action] = child
                path.append(child)
                length = steps_left - child.depth
                if self.depth is not None:
                    length = min(length, self.depth)
                if values is None:
                    below = rollout_returns(next_state, reward, child.state, length, self.rollouts, self.gamma, rng)
                else:
                    below = values[length, child.state : child.state + 1]  # (1,) exact best return
                returns = child.edge_reward + self.gamma * below  # (R,)
            else:  # a leaf at the episode's end: nothing below it
                returns = np.full(self.rollouts, node.edge_reward)
            for i in range(len(path) - 1, 0, -1):  # back up; the root itself holds no value
                path[i].update(returns)
                returns = path[i - 1].edge_reward + self.gamma * returns
            root_node.visits += 1

        return np.array(
            [np.nan if ch is None else ch.value(self.backup) for ch in root_node.children], dtype=np.float64
        )

    def search(self, table: ModelTable, root: int, steps_left: int, rng: np.random.Generator) -> int:
        """The action to take at ``root``: the root child with the highest value (ties at random)."""
        return _argmax_random(self.search_values(table, root, steps_left, rng), rng)


class MCTSPolicy(MCTSPolicyContract, TablePlanner):
    """An MCTS in the table of a freshly sampled ensemble, with its own seeded random generator.

    ``act(state, steps_left)`` at every real step (:class:`~hx.policies.model_table.TablePlanner`);
    ``plan(table, state, steps_left)`` searches a given table.

    Args:
        seed: seed of the numpy Generator behind expansion order, rollouts and ties.
        model, reward, observations, action_space: as :class:`~hx.policies.model_table.TablePlanner`.
        **search: the arguments of :class:`MCTS` (its defaults are the paper's settings).
    """

    def __init__(self, seed: int = 0, *, model: Any = None, reward: Any = None, observations: Any = None,
                 action_space: Any = None, **search: Any) -> None:
        super().__init__(model=model, reward=reward, observations=observations, action_space=action_space)
        self.mcts = MCTS(**search)
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)

    def plan(self, table: ModelTable, state: int, steps_left: int) -> int:
        """Search a fresh tree at ``state`` in ``table`` and return the chosen action."""
        return self.mcts.search(table, state, steps_left, self.rng)

    def get_state(self) -> dict:
        """The generator's state (for a checkpoint)."""
        return {"rng": generator_state(self.rng)}

    def set_state(self, state: dict) -> None:
        set_generator_state(self.rng, state["rng"])

    def __repr__(self) -> str:
        return f"MCTSPolicy({self.mcts!r}, seed={self.seed})"
