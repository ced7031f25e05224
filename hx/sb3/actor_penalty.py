"""The exploration actor's Gaussian with its raw log-std, a squashed sample of it, and MAX's penalty
in the two forms hx offers (``policy.agent.penalty_form``).

SB3's actor (``stable_baselines3.sac.policies.Actor``) outputs a mean ``mu`` and a log-std that
it clamps to [-20, 2]; its action is ``tanh`` of a sample of ``N(mu, exp(log_std))``. MAX's actor
([max] ``sac.py``) squashes its raw log-std output instead, ``LOG_STD_MIN + (LOG_STD_MAX -
LOG_STD_MIN) (tanh(raw) + 1) / 2`` with ``LOG_STD_MIN, LOG_STD_MAX = -20, 2`` (a raw 0 is -9), and
returns ``tanh(mu)``; its ``SAC.update`` adds ``0.001 * mean(mu^2) + 0.001 * mean(log_std^2)`` of
those returned values to the actor's loss. Forms of the penalty ``w * (mean(m^2) + mean(l^2))``:

- ``max``: ``m = tanh(mu)``, ``l`` = MAX's rescaling of the raw log-std output (MAX's ``sac.py``);
- ``pre_tanh``: ``m = mu``, ``l`` = SB3's clamped log-std (hx before issue 33).

In both the agent's distribution stays SB3's (the clamped log-std); only the penalty reads MAX's values.
"""
from __future__ import annotations

import math
from typing import NamedTuple, cast

import torch
from stable_baselines3.sac.policies import LOG_STD_MAX as SB3_LOG_STD_MAX
from stable_baselines3.sac.policies import LOG_STD_MIN as SB3_LOG_STD_MIN
from stable_baselines3.sac.policies import Actor
from torch import nn

from hx.sb3.sac_settings import PENALTY_FORMS

MAX_LOG_STD_MIN, MAX_LOG_STD_MAX = -20.0, 2.0  # [max] sac.py
SQUASH_EPS = 1e-6  # SB3's SquashedDiagGaussianDistribution epsilon
HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


class GaussianHead(NamedTuple):
    """The actor's Gaussian on B states: ``mu`` (B, a), SB3's clamped ``log_std`` (B, a) and the
    raw log-std output before the clamp, ``raw_log_std`` (B, a)."""

    mu: torch.Tensor
    log_std: torch.Tensor
    raw_log_std: torch.Tensor


def gaussian_head(actor: Actor, obs: torch.Tensor) -> GaussianHead:
    """What ``actor.get_action_dist_params(obs)`` computes (without gSDE), and the raw log-std."""
    features = actor.extract_features(obs, actor.features_extractor)
    latent = actor.latent_pi(features)  # (B, h)
    raw = cast(nn.Module, actor.log_std)(latent)  # (B, a); a Linear without gSDE (SB3 types it either)
    return GaussianHead(actor.mu(latent), raw.clamp(SB3_LOG_STD_MIN, SB3_LOG_STD_MAX), raw)


def squashed_sample(head: GaussianHead) -> tuple[torch.Tensor, torch.Tensor]:
    """``(tanh(u), log p(tanh(u)))`` for one reparametrized draw ``u = mu + eps * exp(log_std)``:
    actions (B, a) and their log-densities (B, 1). What SB3's ``log_prob_from_params`` computes (the
    same draw from torch's generator, the same density) in fewer operations: no ``Normal`` object,
    and ``(u - mu) / std`` is ``eps`` itself."""
    eps = torch.empty_like(head.mu).normal_()  # (B, a), drawn as torch's Normal.rsample draws it
    actions = torch.tanh(head.mu + eps * head.log_std.exp())
    log_prob = (-0.5 * eps.square() - head.log_std - HALF_LOG_2PI
                - torch.log(1 - actions.square() + SQUASH_EPS)).sum(dim=1, keepdim=True)
    return actions, log_prob


def max_log_std(raw_log_std: torch.Tensor) -> torch.Tensor:
    """MAX's log-std of a raw output: ``tanh`` rescaled into [MAX_LOG_STD_MIN, MAX_LOG_STD_MAX]."""
    return MAX_LOG_STD_MIN + 0.5 * (MAX_LOG_STD_MAX - MAX_LOG_STD_MIN) * (torch.tanh(raw_log_std) + 1)


def actor_penalty(head: GaussianHead, weight: float, form: str) -> torch.Tensor:
    """``weight * (mean(m^2) + mean(l^2))`` in ``form`` (module docstring); a 0-d tensor.

    Raises:
        ValueError: if ``form`` is not one of :data:`PENALTY_FORMS`.
    """
    if form == "max":
        mean, log_std = torch.tanh(head.mu), max_log_std(head.raw_log_std)
    elif form == "pre_tanh":
        mean, log_std = head.mu, head.log_std
    else:
        raise ValueError(f"penalty_form={form!r}: expected one of {list(PENALTY_FORMS)}")
    return weight * (mean.square().mean() + log_std.square().mean())
