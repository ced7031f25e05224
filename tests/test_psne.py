"""PSNE: SB3 SAC acting with parameter-space noise on its actor, the noise scale adapted to a target."""
from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

import hx.envs  # noqa: F401
from hx.sb3.sac_agent import SACSettings, make_sac
from hx.task_agents.psne import PSNESAC

SMALL = SACSettings(batch_size=16, hidden_sizes=[16, 16], buffer_size=500)


def agent(**kw):
    torch.manual_seed(0)
    env = gym.make("hx/HalfCheetah-v0", max_episode_steps=30)
    return make_sac(env, SMALL, device="cpu", cls=PSNESAC, learning_starts=0, **kw)


def test_the_perturbed_actor_acts_and_the_real_one_is_untouched():
    psne = agent(initial_std=0.5, resample_every=1000)
    before = {k: v.clone() for k, v in psne.actor.state_dict().items()}
    psne._last_obs = np.zeros((1, 17), np.float32)
    action, buffer_action = psne._sample_action(learning_starts=0)
    obs = torch.zeros(1, 17)
    with torch.no_grad():
        noisy = psne.perturbed(obs, deterministic=True).numpy()
        clean = psne.actor(obs, deterministic=True).numpy()
    np.testing.assert_allclose(buffer_action, noisy, atol=1e-6)
    assert np.abs(noisy - clean).max() > 1e-3 and np.all(np.abs(action) <= 1)
    for key, value in psne.actor.state_dict().items():
        torch.testing.assert_close(value, before[key])


@pytest.mark.parametrize("target,moves", [(1e-6, "down"), (10.0, "up")])
def test_sigma_tracks_the_target_action_distance(target, moves):
    psne = agent(initial_std=0.1, target_distance=target, adaptation=1.5)
    psne.learn(total_timesteps=40)  # fills the buffer, perturbs
    start = psne.noise_std
    psne.adapt()
    assert psne.last_distance > 0
    assert (psne.noise_std < start) if moves == "down" else (psne.noise_std > start)


def test_bad_noise_settings_name_the_key():
    with pytest.raises(ValueError, match=r"task_agent.adaptation"):
        agent(adaptation=1.0)
