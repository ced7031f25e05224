"""Parameter-space noise for SAC's actor (Plappert et al. 2017; supplement A.3).

The agent acts with a perturbed copy of its actor: every actor weight plus N(0, sigma^2), the
perturbed actor's deterministic action taken in the env. The copy is redrawn every
``resample_every`` steps, and sigma is adapted every ``adapt_every`` steps so that the distance it
induces in action space, ``d = sqrt(mean_(s, i) (pi(s)_i - pi~(s)_i)^2)`` over recent states, tracks
``target_distance``: sigma is divided by ``adaptation`` when d is above the target, multiplied
otherwise. Training is SB3's SAC, untouched; only the action SB3 takes in the env is replaced.
"""
from __future__ import annotations

import copy

import numpy as np
import torch
from stable_baselines3.sac.policies import Actor

from hx.sb3.eager_sac import EagerSAC
from hx.sb3.sac_state import replay_of
from hx.task_agents.base import TaskAgent
from hx.task_agents.contracts import PSNEContract


class PSNESAC(EagerSAC):
    """SB3 SAC exploring with parameter-space noise on its actor.

    Args:
        initial_std: sigma at the start.
        target_distance: delta, the action-space distance the noise should induce.
        adaptation: alpha > 1, the factor sigma moves by at each adaptation.
        adapt_every: env steps between adaptations of sigma.
        resample_every: env steps between fresh perturbations.
        distance_batch: recent replay states the distance is measured on.
        *args, **kwargs: those of ``stable_baselines3.SAC``.
    """

    def __init__(self, *args, initial_std: float = 0.1, target_distance: float = 0.2, adaptation: float = 1.01,
                 adapt_every: int = 50, resample_every: int = 1000, distance_batch: int = 256, **kwargs) -> None:
        PSNE.check_params(dict(initial_std=initial_std, target_distance=target_distance, adaptation=adaptation,
                               adapt_every=adapt_every, resample_every=resample_every, distance_batch=distance_batch))
        super().__init__(*args, **kwargs)
        self.noise_std, self.target_distance, self.adaptation = float(initial_std), float(target_distance), adaptation
        self.adapt_every, self.resample_every, self.distance_batch = adapt_every, resample_every, distance_batch
        self.perturbed: Actor | None = None
        self.last_distance = float("nan")

    def extra_state(self) -> dict:
        """The noise scale and the current perturbed actor (checkpoints, hx.sb3.sac_state)."""
        perturbed = None if self.perturbed is None else self.perturbed.state_dict()
        return {"noise_std": self.noise_std, "last_distance": self.last_distance, "perturbed": perturbed}

    def load_extra_state(self, state: dict) -> None:
        self.noise_std, self.last_distance = float(state["noise_std"]), float(state["last_distance"])
        self.perturbed = None
        if state["perturbed"] is not None:
            perturbed = copy.deepcopy(self.actor)
            perturbed.load_state_dict(state["perturbed"])
            self.perturbed = perturbed

    @torch.no_grad()
    def perturb(self) -> None:
        """Redraw the perturbed actor: a copy of the actor with N(0, sigma^2) added to every weight."""
        perturbed = copy.deepcopy(self.actor)
        for p in perturbed.parameters():
            p.add_(torch.randn_like(p) * self.noise_std)
        self.perturbed = perturbed

    @torch.no_grad()
    def action_distance(self, obs: torch.Tensor) -> float:
        """RMS distance between the actor's and the perturbed actor's deterministic actions at ``obs``."""
        if self.perturbed is None:
            raise RuntimeError("no perturbed actor drawn yet (perturb)")
        mean = self.actor(obs, deterministic=True)  # (B, a), in [-1, 1]
        noisy = self.perturbed(obs, deterministic=True)
        return float((mean - noisy).pow(2).mean().sqrt())

    def adapt(self) -> None:
        """Move sigma towards the target distance, measured on recent replay states."""
        replay = replay_of(self)
        size = replay.size()
        if size == 0 or self.perturbed is None:
            return
        data = replay.sample(min(self.distance_batch, size))
        self.last_distance = self.action_distance(data.observations)
        if self.last_distance > self.target_distance:
            self.noise_std /= self.adaptation
        else:
            self.noise_std *= self.adaptation
        self.logger.record("psne/noise_std", self.noise_std)  # to MLflow when due (hx.sb3.logger)
        self.logger.record("psne/action_distance", self.last_distance)

    def _sample_action(self, learning_starts: int, action_noise=None, n_envs: int = 1):
        if self.num_timesteps < learning_starts:
            return super()._sample_action(learning_starts, action_noise, n_envs)
        if self.perturbed is None or self.num_timesteps % self.resample_every == 0:
            self.perturb()
        if self.num_timesteps % self.adapt_every == 0:
            self.adapt()
        perturbed, last_obs = self.perturbed, self._last_obs
        assert perturbed is not None and last_obs is not None  # drawn above; SB3 resets the env before sampling
        obs, _ = self.policy.obs_to_tensor(last_obs)
        with torch.no_grad():
            scaled = perturbed(obs, deterministic=True).cpu().numpy()  # (n_envs, a) in [-1, 1]
        scaled = np.clip(scaled, -1, 1)
        return self.policy.unscale_action(scaled), scaled


class PSNE(PSNEContract, TaskAgent):
    """The task agent as :class:`PSNESAC`: SAC exploring with parameter-space noise on its actor."""

    sac_class = PSNESAC

    def __init__(self, **params) -> None:
        self.check_params(params)
        self.params = dict(params)

    def sac_kwargs(self) -> dict:
        return dict(self.params)
