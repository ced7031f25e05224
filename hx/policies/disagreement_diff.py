"""Differentiable disagreement [supp A.2; Pathak et al. 2019]: the policy ascends the ensemble variance.

No RL reward and no critic: the ensemble's disagreement at ``(s, pi(s))`` is a differentiable function
of the action, so the actor is trained by gradient ascent on it, back-propagated through the frozen
models (docs/methods.md section 3). After every refit of the model:

    repeat ``updates`` times:
        s_0 ~ the real exploration buffer                                  (B, d)
        for t < horizon:
            a_t, log pi(a_t | s_t) = actor.rsample(s_t)   (reparameterized, tanh-squashed)
            r_t = reward(models.predict(s_t, a_t))                          (B,)
            s_{t+1} = the prediction of one randomly chosen model per row   (B, d)
        loss = -mean_B(sum_t r_t) + entropy_coef * mean_{B,t}(log pi(a_t | s_t))
        one step of the actor's own Adam optimizer

The actor is an SB3 SAC agent's (``self.agent.actor``, built by :func:`make_sac` from the method's
Table 1 settings), so its hidden sizes are Table 1's and ``experiment=transfer`` copies it into the
task agent exactly as it copies ``sac_imagination``'s. The agent's critics and replay buffer are
never used.
"""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from gymnasium import spaces

from hx.core.buffer import TransitionBuffer
from hx.core.rng_state import generator_state, set_generator_state
from hx.models.base import DynamicsModel
from hx.policies.base import ExplorationPolicy
from hx.policies.contracts import DifferentiableDisagreementContract
from hx.rewards.base import IntrinsicReward
from hx.rewards.normalization import RewardNorm
from hx.sb3.explore_sac import set_state_normalization
from hx.sb3.imagination_env import ImaginationVecEnv
from hx.sb3.logger import TrainLog
from hx.sb3.sac_agent import SACSettings, make_sac, save_agent
from hx.sb3.sac_state import agent_state, load_agent_state

# The entropy bonus is weighed against a one-step reward (not a discounted sum of them, as in SAC),
# so it is much smaller than Table 1's alpha = 0.02: enough to keep log_std off its floor, small
# next to the variance reward of a model that still disagrees.
DEFAULT_ENTROPY_COEF = 1e-3


class DifferentiableDisagreement(DifferentiableDisagreementContract, ExplorationPolicy):
    """The ``disagreement_diff`` policy.

    Args:
        observation_space, action_space: the real env's Box spaces (bounded actions).
        model: the dynamics model whose sampled members are differentiated through (never trained here).
        reward: a differentiable intrinsic reward of the predictions alone (``variance``, ``jrd``);
            rewards that need the observed next state (``icm``) do not apply.
        sac: SAC hyper-parameters (:class:`SACSettings` or a mapping of its fields): the actor's
            hidden sizes and learning rate.
        updates: gradient steps on the actor after every refit.
        batch_size: real start states per gradient step (drawn with replacement from the buffer).
        horizon: imagined steps per start state; the rewards along the trajectory are summed.
        entropy_coef: weight of ``log pi(a|s)`` in the loss (a bonus on entropy); 0 disables it.
        normalize_states: the actor reads states normalized with the model's normalizer, as it is at
            each refit (as MAX's agents do, hx.sb3.explore_sac); False: raw states.
        start: ``"buffer"`` (the default, Pathak et al.'s: the objective is taken at states of the
            collected data): every gradient step's start states are drawn from the whole buffer;
            ``"current"``: all ``batch_size`` rows start at the real state the actor acts from next,
            as the SAC agent's imagination does (``policy.start=current``; the ablation that aligns
            the two).
        deterministic: step the real env with the actor's mean action, as the SAC agent does
            (``policy.deterministic=true``); False (the default): sample from the actor.
        reward_norm: how the reward is scaled in the loss (:class:`RewardNorm` or a mapping of its
            fields): ``kind=none`` (the default) as the reward gives it; ``return_std`` divided by the
            running std of the rollouts' summed rewards (each start state's rollout is one whole return:
            there is no stream to carry between gradient steps), so that the entropy weight faces a
            reward of unit scale. None: ``none``.
        seed: seeds the draws of start states and followed models, and the action space.
        device: torch device of the actor.
        train_log: where the actor's loss goes (``sac/explore/actor_loss`` and ``n_updates``, at the
            end of each update, step = real env steps); None: nowhere.
    """

    def __init__(self, *, observation_space: spaces.Box, action_space: spaces.Box,
                 model: DynamicsModel, reward: IntrinsicReward, sac: SACSettings | Mapping | None = None,
                 updates: int = 100, batch_size: int = 256, horizon: int = 1,
                 entropy_coef: float = DEFAULT_ENTROPY_COEF, normalize_states: bool = True,
                 reward_norm: RewardNorm | Mapping | None = None, start: str = "buffer",
                 deterministic: bool = False, seed: int = 0,
                 device: torch.device | str = "cpu", train_log: TrainLog | None = None) -> None:
        if model is None or reward is None:
            raise ValueError("policy=disagreement_diff differentiates an intrinsic reward through a "
                             "dynamics model; it needs both (pick method=disagreement_diff, or a model "
                             "and reward=variance|jrd)")
        if reward.needs_next_obs:
            raise ValueError(f"policy=disagreement_diff ascends a reward of the predictions at (s, pi(s)); "
                             f"{type(reward).__name__} needs the observed next state (use reward=variance|jrd)")
        self.check_params(dict(updates=updates, batch_size=batch_size, horizon=horizon, entropy_coef=entropy_coef,
                               normalize_states=normalize_states, start=start, deterministic=deterministic))
        self.start, self.deterministic = start, bool(deterministic)
        self.normalize_states = bool(normalize_states)
        self.normalizer = RewardNorm.create(reward_norm).make()  # None: the reward as given
        if not isinstance(action_space, spaces.Box) or not np.all(np.isfinite(action_space.low)) \
                or not np.all(np.isfinite(action_space.high)):
            raise ValueError(f"policy=disagreement_diff needs a bounded Box action space, got {action_space}")
        self.model, self.reward = model, reward
        self.updates, self.batch_size, self.horizon = updates, batch_size, horizon
        self.entropy_coef = float(entropy_coef)
        self.device = torch.device(device)
        self.generator = torch.Generator().manual_seed(int(seed))
        self.action_space = action_space
        self.action_space.seed(int(seed))
        # SB3 needs an env to build an agent: a never-stepped imagination VecEnv carries the spaces.
        # The replay buffer is never filled, so it is kept tiny.
        settings = SACSettings.create(sac)
        self.settings = dataclasses.replace(settings, buffer_size=1)
        venv = ImaginationVecEnv(observation_space, action_space, n_actors=1, horizon=1, seed=seed)
        log = None if train_log is None else train_log.writer("sac/explore")
        self.agent = make_sac(venv, self.settings, device=self.device, normalized_states=self.normalize_states, log=log)
        self.low = torch.as_tensor(action_space.low, dtype=torch.float32, device=self.device)  # (a,)
        self.high = torch.as_tensor(action_space.high, dtype=torch.float32, device=self.device)  # (a,)
        self.n_updates = 0  # refits trained on so far

    def _to_env_actions(self, squashed: torch.Tensor) -> torch.Tensor:
        """(B, a) actions in [-1, 1] -> the env's action space (SB3's ``unscale_action``, differentiable)."""
        return self.low + 0.5 * (squashed + 1.0) * (self.high - self.low)

    def objective(self, models, start: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The differentiable ``horizon``-step rollout of the actor from ``start``.

        Args:
            models: the m sampled models (``model.sample()``), weights detached.
            start: (B, d) real start states.

        Returns:
            ``(rewards (horizon, B), log_probs (horizon, B))`` with gradients to the actor's
            parameters, and the (B,) summed reward.
        """
        state = start.to(self.device, torch.float32)  # (B, d)
        rows = torch.arange(state.shape[0], device=self.device)
        rewards, log_probs = [], []
        for t in range(self.horizon):
            squashed, log_prob = self.agent.actor.action_log_prob(state)  # (B, a), (B,)
            pred = models.predict(state, self._to_env_actions(squashed))  # next_obs: (m, B, d)
            rewards.append(self.reward(pred).to(self.device))  # (B,)
            log_probs.append(log_prob)
            if t + 1 < self.horizon:  # each row follows one randomly chosen model, as in imagination
                followed = torch.randint(models.size, (state.shape[0],), generator=self.generator)
                state = pred.next_obs[followed.to(pred.next_obs.device), rows.to(pred.next_obs.device)]
                state = torch.nan_to_num(state, nan=0.0, posinf=1e6, neginf=-1e6).to(self.device)  # (B, d)
        rewards_t, log_probs_t = torch.stack(rewards), torch.stack(log_probs)  # (horizon, B) each
        return rewards_t, log_probs_t, rewards_t.sum(dim=0)

    def update(self, buffer: TransitionBuffer, state: np.ndarray | None = None) -> dict[str, float]:
        """``updates`` gradient steps of the actor after a refit of the model, from start states
        drawn from the whole buffer, or all at ``state`` (d,), the real state it acts from next
        (``start="current"``).

        Returns:
            ``{"diff_reward": r}``: the mean reward per imagined step (over the batch and the
            horizon) at the last gradient step, unscaled.
        """
        obs, _, _ = buffer.tensors()  # (N, d)
        if obs.shape[0] == 0:
            raise ValueError("disagreement_diff.update needs a non-empty buffer of real states")
        if self.normalize_states:
            set_state_normalization(self.agent, *self.model.state_statistics())
        current = None
        if self.start == "current":
            if state is None:
                raise ValueError("disagreement_diff with start=current needs the current real state")
            current = torch.as_tensor(np.asarray(state), dtype=obs.dtype, device=obs.device).reshape(1, -1)
            current = current.expand(self.batch_size, -1)  # (B, d): every row at the real state
        models = self.model.sample()
        optimizer = self.agent.actor.optimizer
        self.agent.actor.set_training_mode(True)
        last, last_loss = float("nan"), float("nan")
        for _ in range(self.updates):
            idx = torch.randint(obs.shape[0], (self.batch_size,), generator=self.generator)
            starts = obs[idx.to(obs.device)] if current is None else current  # (B, d)
            rewards, log_probs, total = self.objective(models, starts)
            if self.normalizer is not None:  # this step's returns enter the moments, then divide
                self.normalizer.observe_values(total)
                total = total / self.normalizer.divisor()
            loss = -total.mean() + self.entropy_coef * log_probs.mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            last, last_loss = float(rewards.detach().mean()), float(loss.detach())
        self.agent.actor.set_training_mode(False)
        self.n_updates += 1
        self.agent.logger.record("train/actor_loss", last_loss)  # SB3's logger, as SB3's SACs log theirs
        self.agent.logger.record("train/n_updates", self.n_updates * self.updates)
        self.agent.logger.dump(step=len(buffer))
        return {"diff_reward": last}

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The actor's action (sampled, or its mean with ``deterministic``); random before the first update."""
        if self.n_updates == 0:
            return self.action_space.sample()
        action, _ = self.agent.predict(obs, deterministic=self.deterministic)
        return action

    def get_state(self) -> dict:
        """The actor and its optimizer (inside the SB3 agent), the update count, the draws."""
        return {"agent": agent_state(self.agent), "n_updates": self.n_updates,
                "generator": generator_state(self.generator),
                "action_space": generator_state(self.action_space.np_random),
                "reward_norm": None if self.normalizer is None else self.normalizer.get_state()}

    def set_state(self, state: dict) -> None:
        load_agent_state(self.agent, state["agent"])
        self.n_updates = int(state["n_updates"])
        set_generator_state(self.generator, state["generator"])
        set_generator_state(self.action_space.np_random, state["action_space"])
        if self.normalizer is not None and state.get("reward_norm") is not None:
            self.normalizer.set_state(state["reward_norm"])  # a checkpoint of older code has none: fresh

    def save(self, path: Path) -> Path | None:
        """Save the agent as an SB3 zip (loadable with ``stable_baselines3.SAC.load``); None if untrained."""
        return save_agent(self.agent if self.n_updates else None, path)
