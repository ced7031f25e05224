"""MAX's actor penalty as MAX's sac.py computes it (hx.sb3.actor_penalty), and the old form one
override away (``policy.agent.penalty_form``)."""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from gymnasium import spaces

from hx.cli.validation import validate
from hx.core.params import ConfigError
from hx.sb3.actor_penalty import GaussianHead, actor_penalty, gaussian_head, max_log_std
from hx.sb3.explore_sac import AgentTerms, ExploreSAC
from hx.sb3.imagination_env import ImaginationVecEnv
from hx.sb3.sac_agent import SACSettings, make_sac


def head(mu, raw):
    mu, raw = torch.tensor(mu, dtype=torch.float64), torch.tensor(raw, dtype=torch.float64)
    return GaussianHead(mu, raw.clamp(-20, 2), raw)


def test_maxs_log_std_maps_a_raw_zero_to_minus_nine_and_stays_in_its_bounds():
    # MAX's LOG_STD_MIN, LOG_STD_MAX = -20, 2: -20 + 11 (tanh(raw) + 1)
    raw = torch.tensor([0.0, math.atanh(1 / 11), math.atanh(-1 / 11), math.atanh(9 / 11), 50.0, -50.0],
                       dtype=torch.float64)
    expected = torch.tensor([-9.0, -8.0, -10.0, 0.0, 2.0, -20.0], dtype=torch.float64)
    torch.testing.assert_close(max_log_std(raw), expected)


def test_the_max_form_is_maxs_penalty_on_hand_computed_numbers():
    # tanh(mu) = 0.5, -0.5, 0, 0.8 -> mean of squares (0.25 + 0.25 + 0 + 0.64) / 4 = 0.285
    mu = [[math.atanh(0.5), math.atanh(-0.5)], [0.0, math.atanh(0.8)]]
    # MAX's log-std -9, -8, -10, 0 -> mean of squares (81 + 64 + 100 + 0) / 4 = 61.25
    raw = [[0.0, math.atanh(1 / 11)], [math.atanh(-1 / 11), math.atanh(9 / 11)]]
    got = actor_penalty(head(mu, raw), 1e-3, "max")
    assert got.item() == pytest.approx(1e-3 * 0.285 + 1e-3 * 61.25, rel=1e-12)


def test_the_pre_tanh_form_reads_the_mean_and_sb3s_clamped_log_std():
    mu = [[1.0, -2.0], [0.0, 3.0]]  # mean of squares 14 / 4 = 3.5
    raw = [[-25.0, 3.0], [1.0, 0.0]]  # clamped to -20, 2, 1, 0: mean of squares 405 / 4 = 101.25
    assert actor_penalty(head(mu, raw), 1e-3, "pre_tanh").item() == pytest.approx(1e-3 * (3.5 + 101.25), rel=1e-12)
    # the same numbers in MAX's form: tanh(mu) and tanh-rescaled raw outputs, far from the clamped ones
    t = np.tanh(np.array(mu))
    log_std = -20 + 11 * (np.tanh(np.array(raw)) + 1)
    expected = 1e-3 * ((t**2).mean() + (log_std**2).mean())
    assert actor_penalty(head(mu, raw), 1e-3, "max").item() == pytest.approx(expected)
    with pytest.raises(ValueError, match="penalty_form='tanh'"):
        actor_penalty(head(mu, raw), 1e-3, "tanh")


def test_the_head_is_sb3s_gaussian_with_the_raw_log_std_before_its_clamp():
    box = spaces.Box(-1.0, 1.0, (3,), np.float32)
    torch.manual_seed(0)
    agent = make_sac(ImaginationVecEnv(box, spaces.Box(-1.0, 1.0, (2,), np.float32), n_actors=2, horizon=2),
                     SACSettings(hidden_sizes=[8], buffer_size=16), device="cpu", cls=ExploreSAC)
    with torch.no_grad():
        agent.actor.log_std.bias.copy_(torch.tensor([-30.0, 5.0]))  # outside SB3's [-20, 2] on purpose
    obs = torch.randn(5, 3)
    got = gaussian_head(agent.actor, obs)
    mu, log_std, _ = agent.actor.get_action_dist_params(obs)
    torch.testing.assert_close(got.mu, mu, rtol=0, atol=0)
    torch.testing.assert_close(got.log_std, log_std, rtol=0, atol=0)
    assert (got.raw_log_std[:, 0] < -20).all() and (got.raw_log_std[:, 1] > 2).all()
    assert (log_std[:, 0] == -20).all() and (log_std[:, 1] == 2).all()


def test_penalty_form_defaults_to_max_and_a_bad_value_names_the_key(compose_cfg):
    assert AgentTerms.create(None).penalty_form == "max"
    assert compose_cfg(["env=acrobot", "method=max"]).policy.agent.penalty_form == "max"
    cfg = compose_cfg(["env=acrobot", "method=max", "policy.agent.penalty_form=pre_tanh"])
    validate(cfg)
    assert AgentTerms.create(cfg.policy.agent).sac_kwargs()["penalty_form"] == "pre_tanh"
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(["env=acrobot", "method=max", "policy.agent.penalty_form=tanh"]))
    assert "policy.agent.penalty_form='tanh'" in str(err.value) and "max or pre_tanh" in str(err.value)
    with pytest.raises(ConfigError, match=r"policy\.agent\.penalty_form=3"):
        AgentTerms(penalty_form=3)
