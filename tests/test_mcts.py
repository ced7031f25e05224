"""MCTS over a tabulated model (hx.policies): tabulation, search behaviour, rollout horizon."""
from __future__ import annotations

import numpy as np
import pytest
import torch

from hx.envs import ChainEnv
from hx.models.prediction import Prediction
from hx.policies import MCTS, MCTSPolicy, ModelTable, RandomPolicy, rollout_returns, tabulate
from hx.policies.table_values import horizon_values
from hx.rewards import Variance

LEFT, RIGHT = 0, 1


def chain_table(n: int, rewards: dict[tuple[int, int], float], default: float = 0.0) -> ModelTable:
    """A plain chain (action 0 left, 1 right, clamped) with the given (state, action) rewards."""
    s = torch.arange(n)
    next_state = torch.stack([(s - 1).clamp(min=0), (s + 1).clamp(max=n - 1)], dim=1)  # (n, 2)
    reward = torch.full((n, 2), default)
    for (state, action), value in rewards.items():
        reward[state, action] = value
    return ModelTable(next_state, reward)


def pick_rate(mcts: MCTS, table: ModelTable, root: int, action: int, seeds: int = 20, steps_left: int = 49):
    picks = [mcts.search(table, root, steps_left, np.random.default_rng(s)) for s in range(seeds)]
    return float(np.mean(np.array(picks) == action))


@pytest.mark.parametrize("action", [LEFT, RIGHT])
def test_picks_the_untried_action_where_models_disagree(action):
    """Reward (disagreement) only at (root, action): the search takes that action."""
    table = chain_table(10, {(3, action): 0.01})
    assert pick_rate(MCTS(), table, root=3, action=action) >= 0.9


@pytest.mark.parametrize("target", [6, 7])
def test_heads_toward_a_rewarding_pair_a_few_steps_away(target):
    table = chain_table(10, {(target, RIGHT): 0.01})
    assert pick_rate(MCTS(), table, root=3, action=RIGHT) >= 0.85
    assert pick_rate(MCTS(normalize_q=True), table, root=3, action=RIGHT) >= 0.75


def test_max_backup_keeps_rare_deep_novelty_that_mean_averages_away():
    """Left: mild reward everywhere (0.05 per step). Right: one transition worth 1.0, six steps
    deep, which few random rollouts hit. The mean backup prefers the sure mild reward; the max
    backup remembers the rare large one."""
    table = chain_table(20, {(s, a): 0.05 for s in range(5) for a in (LEFT, RIGHT)} | {(11, RIGHT): 1.0})
    mean_rate = pick_rate(MCTS(backup="mean"), table, root=5, action=RIGHT)
    max_rate = pick_rate(MCTS(backup="max"), table, root=5, action=RIGHT)
    assert max_rate >= 0.6
    assert max_rate >= mean_rate + 0.4


@pytest.mark.parametrize("depth", [None, 10, 2])
@pytest.mark.parametrize("backup", ["mean", "max"])
def test_rollouts_never_exceed_steps_left(depth, backup):
    """Reward 1 on every step and gamma = 1: a return counts the steps taken below the root."""
    table = chain_table(10, {}, default=1.0)
    for steps_left in (1, 3, 6):
        values = MCTS(depth=depth, backup=backup).search_values(table, 4, steps_left, np.random.default_rng(0))
        # a return counts tree steps t plus min(depth, steps_left - t) rollout steps
        horizon = steps_left if depth is None else min(steps_left, 1 + depth)
        assert not np.isnan(values).any()
        assert (values <= steps_left).all() and (values >= horizon).all()
        if depth is None:
            assert (values == steps_left).all()


def test_rollout_returns_batched_and_discounted():
    table = chain_table(6, {}, default=1.0)
    ns, r = table.next_state.numpy(), table.reward.numpy().astype(np.float64)
    out = rollout_returns(ns, r, start=2, length=4, n=7, gamma=0.5, rng=np.random.default_rng(0))
    assert out.shape == (7,)
    np.testing.assert_allclose(out, 1 + 0.5 + 0.25 + 0.125)
    assert (rollout_returns(ns, r, 2, 0, 3, 1.0, np.random.default_rng(0)) == 0).all()
    # a reward only at state 5 via RIGHT: only trajectories that get there score
    ns_r = chain_table(6, {(4, RIGHT): 1.0})
    out = rollout_returns(ns_r.next_state.numpy(), ns_r.reward.numpy(), 0, 3, 50, 1.0, np.random.default_rng(0))
    assert (out == 0).all()  # state 4 is 4 steps away from 0


class FakeModels:
    """E members that predict the chain's next one-hot plus member noise; they disagree (in
    ``mean``) only at one (state, action) pair."""

    def __init__(self, env: ChainEnv, disagree_at: tuple[int, int], members: int = 3) -> None:
        self.table = torch.as_tensor(env.transition_table())
        self.n = env.n_states
        self.disagree_at = disagree_at
        self.members = members
        self.calls = 0

    def predict(self, obs: torch.Tensor, act: torch.Tensor) -> Prediction:
        self.calls += 1
        state, action = obs.argmax(-1), act.argmax(-1)  # (B,)
        nxt = torch.nn.functional.one_hot(self.table[state, action], self.n).float()  # (B, n)
        noise = 0.2 * torch.randn(self.members, *nxt.shape, generator=torch.Generator().manual_seed(0))
        next_obs = nxt + noise  # (E, B, n): snapping must undo the noise
        mean = torch.zeros(self.members, obs.shape[0], 2)
        hit = (state == self.disagree_at[0]) & (action == self.disagree_at[1])
        mean[:, hit] = torch.arange(self.members, dtype=torch.float32).view(-1, 1, 1)
        return Prediction(mean=mean, var=None, next_obs=next_obs)


def test_tabulate_against_fake_model():
    env = ChainEnv(n_states=12, layout_seed=4)
    models = FakeModels(env, disagree_at=(5, 1))
    # the fake disagrees in its output
    table = tabulate(models, torch.as_tensor(env.observations()), torch.eye(2), Variance(space="output"))
    assert models.calls == 1
    assert table.next_state.dtype == torch.long and table.next_state.shape == (12, 2)
    np.testing.assert_array_equal(table.next_state.numpy(), env.transition_table())
    expected = torch.zeros(12, 2)
    expected[5, 1] = 2 * torch.arange(3.0).var(unbiased=False)  # both dims spread alike
    torch.testing.assert_close(table.reward, expected)
    # and the search on that table goes for the disagreement when it is one step away
    policy = MCTSPolicy(seed=0)
    assert policy.plan(table, 5, 20) == 1


def test_tabulate_rejects_rewards_that_need_next_obs():
    class NeedsNext:
        needs_next_obs = True

        def __call__(self, pred, next_obs=None):
            return pred.mean.sum((0, 2))

    env = ChainEnv(n_states=4)
    with pytest.raises(ValueError, match="next observation"):
        tabulate(FakeModels(env, (0, 0)), torch.as_tensor(env.observations()), torch.eye(2), NeedsNext())


def test_policies_seeded_and_validated():
    table = chain_table(10, {})
    a = [MCTSPolicy(seed=3).plan(table, 4, 10) for _ in range(2)]
    assert a[0] == a[1]
    rp = RandomPolicy(2, seed=1)
    acts = [rp.act(table, 0, 5) for _ in range(50)]
    again = RandomPolicy(2, seed=1)
    assert set(acts) == {0, 1} and acts == [again.act() for _ in range(50)]
    with pytest.raises(ValueError, match="backup"):
        MCTS(backup="median")
    with pytest.raises(ValueError, match="steps_left"):
        MCTS().search(table, 0, 0, np.random.default_rng(0))
    with pytest.raises(ValueError, match="root"):
        MCTS().search(table, 10, 5, np.random.default_rng(0))
    with pytest.raises(ValueError, match="reward shape"):
        ModelTable(torch.zeros(3, 2, dtype=torch.long), torch.zeros(3))


def test_exact_leaf_values_find_novelty_far_beyond_random_rollouts():
    """One novel transition 18 states to the right of the root (the chain's stall, docs/methods.md section 3):
    random rollouts to the episode's end rarely reach it; exact leaf values always do."""
    table = chain_table(40, {(21, RIGHT): 0.05}, default=1e-4)
    exact = pick_rate(MCTS(leaf="values", depth=None), table, root=3, action=RIGHT)
    rollouts = pick_rate(MCTS(depth=None), table, root=3, action=RIGHT)
    assert exact == 1.0
    assert rollouts < 0.8


def test_horizon_values_is_backward_induction():
    table = chain_table(6, {(4, RIGHT): 1.0})
    values = horizon_values(table.next_state.numpy(), table.reward.numpy(), horizon=4)
    assert values.shape == (5, 6)
    # from state 1 the rewarding pair (4, right) takes 4 steps: reachable with h = 4, not h = 3
    assert values[3, 1] == 0.0 and values[4, 1] == 1.0
    # staying next to it collects it once per two steps (right, left, right, ...)
    assert values[4, 4] == 2.0
    discounted = horizon_values(table.next_state.numpy(), table.reward.numpy(), horizon=4, gamma=0.5)
    assert discounted[4, 1] == pytest.approx(0.5**3)
