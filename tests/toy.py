"""Small fitted dynamics models on a known toy system, shared by the policy tests."""
from __future__ import annotations

import torch

from hx.core.buffer import TransitionBuffer
from hx.models.ensemble import Ensemble

OBS, ACT = 3, 2


def fitted(cls=Ensemble, members: int = 4, seed: int = 0):
    """A model of ``cls`` fitted on 200 transitions of ``s' = s + 0.1 tanh(a W) + noise``.

    Returns ``(model, obs, act, next_obs)``, the data as (200, ...) tensors.
    """
    torch.manual_seed(seed)
    model = cls(obs_dim=OBS, act_dim=ACT, ensemble_size=members, hidden_sizes=[16, 16],
                fit={"every": 1, "steps": 20, "batch_size": 32})
    obs, act = torch.randn(200, OBS), torch.rand(200, ACT) * 2 - 1
    next_obs = obs + 0.1 * torch.tanh(act @ torch.ones(ACT, OBS)) + 0.01 * torch.randn(200, OBS)
    model.fit(obs, act, next_obs)
    return model, obs, act, next_obs


def buffer_of(obs, act, next_obs) -> TransitionBuffer:
    buffer = TransitionBuffer(obs.shape[1], act.shape[1], capacity=256)
    for row in zip(obs, act, next_obs, strict=True):
        buffer.add(*row)
    return buffer
