"""The chain environment (hx.envs.chain) and its coverage metric (hx.envs.coverage)."""
from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hx.envs
from hx.envs import CHAIN_ID, ChainCoverage, ChainEnv


def test_transition_table_matches_flip_layout():
    env = ChainEnv(n_states=12, layout_seed=3)
    table = env.transition_table()
    assert table.shape == (12, 2)
    for s in range(12):
        right, left = env.right_action[s], 1 - env.right_action[s]
        assert table[s, right] == min(s + 1, 11)
        assert table[s, left] == max(s - 1, 0)
    # the table is what step() does
    for s in range(12):
        for a in range(2):
            env.reset(seed=0)
            env._state = s
            _, _, _, _, info = env.step(a)
            assert info["state"] == table[s, a]


def test_flip_is_mixed_and_depends_on_layout_seed():
    flips = [ChainEnv(n_states=40, layout_seed=k).right_action for k in range(3)]
    assert 0 < flips[0].sum() < 40  # both actions move right somewhere
    assert not np.array_equal(flips[0], flips[1])
    assert not np.array_equal(flips[1], flips[2])
    np.testing.assert_array_equal(flips[0], ChainEnv(n_states=40, layout_seed=0).right_action)
    # the reset seed does not change the layout
    env = ChainEnv(n_states=40, layout_seed=0)
    env.reset(seed=123)
    np.testing.assert_array_equal(env.right_action, flips[0])


def test_episode_length_start_state_and_one_hot_obs():
    env = ChainEnv(n_states=10)
    assert env.episode_length == 19
    obs, info = env.reset(seed=0)
    assert info == {"state": 1}
    assert obs.dtype == np.float32 and obs.shape == (10,)
    np.testing.assert_array_equal(obs, np.eye(10, dtype=np.float32)[1])
    assert env.state_of(obs) == 1
    for t in range(1, 20):
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated
        assert truncated == (t == 19)
        assert obs.sum() == 1.0 and obs[info["state"]] == 1.0
        assert env.state_of(obs) == info["state"]
    assert ChainEnv(n_states=10, episode_length=5).episode_length == 5
    np.testing.assert_array_equal(env.observations(), np.eye(10, dtype=np.float32))


def test_rewards_small_at_zero_large_at_end():
    env = ChainEnv(n_states=5, layout_seed=1)
    env.reset(seed=0)
    left = 1 - env.right_action[1]
    _, r, _, _, info = env.step(left)
    assert info["state"] == 0 and r == pytest.approx(0.001)
    _, r, _, _, info = env.step(1 - env.right_action[0])  # clamped at 0
    assert info["state"] == 0 and r == pytest.approx(0.001)
    rewards = []
    for _ in range(5):
        _, r, _, _, info = env.step(env.right_action[info["state"]])
        rewards.append(r)
    assert info["state"] == 4 and rewards[-1] == 1.0 and rewards[0] == 0.0


def test_coverage_on_scripted_walk():
    env = ChainEnv(n_states=4, layout_seed=0)
    cov = ChainCoverage(4)
    _, info = env.reset(seed=0)
    cov.reset(info["state"])
    assert cov.states_visited == pytest.approx(1 / 4)
    assert cov.transitions_explored == 0.0
    right = env.right_action
    state = info["state"]
    # right, right, right (clamped at 3), left: pairs (1,R) (2,R) (3,R) (3,L); states 1,2,3
    for action in [right[1], right[2], right[3], 1 - right[3]]:
        _, _, _, _, info = env.step(action)
        cov.update(state, action, info["state"])
        state = info["state"]
    assert cov.transitions_explored == pytest.approx(4 / 8)
    assert cov.states_visited == pytest.approx(3 / 4)
    assert not cov.complete
    for s in range(4):
        for a in range(2):
            cov.update(s, a, int(env.transition_table()[s, a]))
    assert cov.complete and cov.transitions_explored == 1.0 and cov.states_visited == 1.0
    assert cov.values() == {"transitions_explored": 1.0, "states_visited": 1.0}
    with pytest.raises(ValueError, match="action"):
        cov.update(0, 2, 1)


def test_check_env_passes():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        check_env(ChainEnv(n_states=8), skip_render_check=True)
        check_env(gymnasium.make(CHAIN_ID, n_states=8, render_mode="ansi").unwrapped)


def test_gymnasium_make_and_idempotent_registration():
    import importlib
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        importlib.reload(hx.envs)  # a second registration must not warn or fail
    env = gymnasium.make(CHAIN_ID, n_states=10)
    obs, info = env.reset(seed=0)
    assert obs.shape == (10,) and info["state"] == 1
    assert env.unwrapped.episode_length == 19
    env.close()


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"n_states": 1}, "n_states"),
        ({"n_states": 2.5}, "n_states"),
        ({"layout_seed": -1}, "layout_seed"),
        ({"episode_length": 0}, "episode_length"),
        ({"render_mode": "human"}, "render_mode"),
    ],
)
def test_invalid_arguments_raise(kwargs, name):
    with pytest.raises(ValueError, match=name) as err:
        ChainEnv(**kwargs)
    assert repr(next(iter(kwargs.values()))) in str(err.value)
