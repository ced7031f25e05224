"""A model-backed SB3 VecEnv: many imagined actors stepped in one batch through sampled models.

MAX-style imagination [max][authors]: every actor starts at a row of the given start states (MAX:
the one current real state; or states drawn from the exploration buffer), its next state is the
prediction of one randomly chosen model, and its reward is the intrinsic reward of all the models'
predictions at (s, a). For a probabilistic model the next state is drawn from the followed
member's Gaussian (MAX's ``model.sample``; ``next_state="mean"`` takes its mean). Episodes last
``horizon`` steps and end by truncation (SB3 bootstraps through them).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

from hx.models.sampled_models import SampledModels
from hx.rewards.base import IntrinsicReward
from hx.rewards.normalization import ReturnNormalizer
from hx.sb3.sac_settings import FOLLOW, NEXT_STATES


class ImaginationVecEnv(VecEnv):
    """``n_actors`` imagined rollouts in sampled dynamics models, as one SB3 VecEnv.

    Call :meth:`set_models` with the models, reward and real start states before the first reset
    (and again after every refit). At each reset the start states are redrawn; the models stay
    until the next ``set_models``.

    Args:
        observation_space: the real env's (flat Box) observation space.
        action_space: the real env's Box action space.
        n_actors: number of parallel imagined actors (SB3's ``num_envs``).
        horizon: steps per imagined episode.
        reward_scale: factor on the intrinsic reward handed to SB3 (SAC v1's reward scale).
        next_state: ``"sample"`` (MAX): a probabilistic model's next state is drawn from the followed
            member's Gaussian; ``"mean"``: its mean. Deterministic models give their prediction either way.
        follow: ``"member"`` (MAX): each actor steps to the prediction of one randomly chosen model;
            ``"mean"`` (some versions of the authors' imagination, ``imagination.py`` at 157a7b4):
            every actor steps to the mean over the sampled models' (mean) predictions.
        seed: seeds the draws of start states, of the followed model and of sampled next states.
        normalizer: with one, every imagined actor is a stream of :class:`ReturnNormalizer` and the
            rewards handed to SB3 are divided by its running return std (``policy.reward_norm``);
            None: rewards as the reward gives them.
    """

    def __init__(self, observation_space: spaces.Box, action_space: spaces.Box, *, n_actors: int,
                 horizon: int, reward_scale: float = 1.0, next_state: str = "sample", follow: str = "member",
                 seed: int = 0, normalizer: ReturnNormalizer | None = None) -> None:
        if n_actors < 1 or horizon < 1:
            raise ValueError(f"n_actors and horizon must be >= 1, got {n_actors}, {horizon}")
        if next_state not in NEXT_STATES:
            raise ValueError(f"policy.next_state must be one of {list(NEXT_STATES)}, got {next_state!r}")
        if follow not in FOLLOW:
            raise ValueError(f"policy.follow must be one of {list(FOLLOW)}, got {follow!r}")
        self.sample_next = next_state == "sample"
        self.follow_mean = follow == "mean"
        self.render_mode = None
        super().__init__(n_actors, observation_space, action_space)
        self.horizon = int(horizon)
        self.reward_scale = float(reward_scale)
        self.normalizer = normalizer
        self.generator = torch.Generator().manual_seed(int(seed))
        self.action_space.seed(int(seed))
        self.models: SampledModels | None = None
        self.resample: Callable[[], SampledModels] | None = None
        self.reward: IntrinsicReward | None = None
        self.starts: torch.Tensor | None = None  # (N, d) real states to start from
        self._reward_sum, self._reward_count, self._nonfinite = 0.0, 0, 0
        self.state: torch.Tensor | None = None  # (n, d) current imagined states
        self.t = 0
        self._actions: np.ndarray | None = None

    def set_models(self, models: SampledModels, reward: IntrinsicReward, starts: torch.Tensor,
                   resample: Callable[[], SampledModels] | None = None) -> None:
        """Imagine in ``models`` (m of them), score by ``reward``, start at rows of ``starts`` (N, d);
        with ``resample``, replace the models by ``resample()`` before every imagined step."""
        if starts.ndim != 2 or starts.shape[0] == 0:
            raise ValueError(f"starts must be a non-empty (N, d) tensor, got shape {tuple(starts.shape)}")
        self.models, self.reward, self.starts = models, reward, starts
        self.resample = resample
        self._reward_sum, self._reward_count, self._nonfinite = 0.0, 0, 0

    def mean_reward(self) -> float:
        """Mean unscaled intrinsic reward of the imagined steps since the last ``set_models``."""
        return self._reward_sum / max(1, self._reward_count)

    def nonfinite_fraction(self) -> float:
        """Fraction of the imagined transitions since the last ``set_models`` whose next state or
        reward was not finite (replaced by finite values and kept in SB3's replay; MAX drops them)."""
        return self._nonfinite / max(1, self._reward_count)

    def _parts(self) -> tuple[SampledModels, IntrinsicReward]:
        """The models and the reward of :meth:`set_models`."""
        if self.models is None or self.reward is None:
            raise RuntimeError("ImaginationVecEnv: call set_models(models, reward, starts) first")
        return self.models, self.reward

    @property
    def _device(self) -> torch.device:
        return self._parts()[0].input_norm.mean.device

    def reset(self) -> np.ndarray:
        if self.models is None or self.starts is None:
            raise RuntimeError("ImaginationVecEnv.reset: call set_models(models, reward, starts) first")
        rows = torch.randint(self.starts.shape[0], (self.num_envs,), generator=self.generator)
        self.state = self.starts[rows.to(self.starts.device)].to(self._device, torch.float32)  # (n, d)
        self.t = 0
        return self.state.cpu().numpy().astype(np.float32)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    @torch.no_grad()
    def imagine(self, state: torch.Tensor, action: torch.Tensor, followed: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """One batched imagined step.

        Args:
            state: (n, d) current states; action: (n, a); followed: (n,) index of the model each
                actor follows.

        Returns:
            ``(next_state (n, d), reward (n,))``: the followed model's predicted next state (drawn
            from its Gaussian for a probabilistic model, ``next_state="sample"``) and the unscaled
            intrinsic reward of all m predictions at (s, a).
        """
        models, intrinsic = self._parts()
        pred = models.predict(state, action)  # next_obs: (m, n, d)
        if self.follow_mean:  # every actor to the models' mean prediction (the authors' variant)
            next_state = pred.next_obs.mean(dim=0)  # (n, d)
            return next_state, intrinsic(pred, next_state)
        arange = torch.arange(state.shape[0], device=state.device)
        next_state = pred.next_obs[followed, arange]  # (n, d)
        if self.sample_next and pred.var is not None:  # var: (m, n, d) in the normalized output space
            std = pred.var[followed, arange].sqrt() * (1.0 if pred.scale is None else pred.scale)  # (n, d) env units
            noise = torch.randn(next_state.shape, generator=self.generator).to(next_state.device)
            next_state = next_state + std * noise
        reward = intrinsic(pred, next_state)  # (n,)
        return next_state, reward

    def step_wait(self):
        if self.resample is not None:
            self.models = self.resample()
        action = torch.as_tensor(self._actions, dtype=torch.float32, device=self._device)  # (n, a)
        followed = torch.randint(self._parts()[0].size, (self.num_envs,), generator=self.generator).to(self._device)
        next_state, reward = self.imagine(self.state, action, followed)
        finite = torch.isfinite(next_state).all(dim=1) & torch.isfinite(reward)  # (n,)
        self._nonfinite += int((~finite).sum())
        next_state = torch.nan_to_num(next_state, nan=0.0, posinf=1e6, neginf=-1e6)  # kept (MAX drops them)
        reward = torch.nan_to_num(reward, nan=0.0, posinf=0.0, neginf=0.0)
        self._reward_sum += float(reward.sum())
        self._reward_count += reward.shape[0]
        if self.normalizer is not None:  # each actor's discounted return enters the moments first
            self.normalizer.observe_stream(reward)
            reward = reward / self.normalizer.divisor()
        reward = reward * self.reward_scale
        self.t += 1
        obs = next_state.cpu().numpy().astype(np.float32)
        rewards = reward.cpu().numpy().astype(np.float32)
        if self.t < self.horizon:
            self.state = next_state
            return obs, rewards, np.zeros(self.num_envs, dtype=bool), [{} for _ in range(self.num_envs)]
        infos = [{"terminal_observation": o, "TimeLimit.truncated": True} for o in obs]
        return self.reset(), rewards, np.ones(self.num_envs, dtype=bool), infos

    def close(self) -> None:
        pass

    # ---- VecEnv plumbing: there are no sub-envs to reach ------------------------------------
    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        if attr_name == "render_mode":
            return [None] * self.num_envs
        raise AttributeError(f"ImaginationVecEnv has no sub-env attribute {attr_name!r}")

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        raise AttributeError("ImaginationVecEnv has no sub-envs to set attributes on")

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        raise AttributeError("ImaginationVecEnv has no sub-envs to call methods on")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * self.num_envs
