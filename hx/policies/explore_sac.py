"""The exploration agent as MAX trains it, on SB3's SAC: what it sees and how it is regularized.

MAX's exploration SAC ([max] ``sac.py``) differs from SB3's in three ways that hx follows by default
(``policy.agent``, conf/policy/agent; docs/fidelity.md has a row for each):

1. **States normalized with the dynamics model's normalizer.** Every state the agent reads - its
   input when acting, the states and next states of its replay when it trains, the imagined states
   of its rollouts - is ``(s - mean) / std`` with the state part of the model's input statistics,
   as they are at the agent's latest retraining. Here that is a features extractor
   (:class:`NormalizedStates`) in front of the actor, the critics and the target critics; its
   statistics are buffers of the policy, so SB3's zip and hx's checkpoints carry them.
2. **A penalty on the policy:** ``policy_penalty * (mean(m^2) + mean(l^2))`` added to the actor's
   loss (MAX: 0.001), which keeps the deterministic action ``tanh(mu)`` that the real env is stepped
   with away from saturation. By default (``penalty_form=max``) ``m = tanh(mu)`` and ``l`` is MAX's
   tanh-rescaled log-std of the actor's raw output, as MAX's ``sac.py`` computes them;
   ``penalty_form=pre_tanh`` penalizes the pre-tanh mean and SB3's clamped log-std instead
   (hx.policies.actor_penalty).
3. **Gradient values clipped** at ``grad_clip`` (MAX: 5) on the actor and the critics before each
   optimizer step.

MAX's agent is SAC v1 (a state-value network and its target); SB3's is SAC v2 (target critics, no
value network). :class:`ExploreSAC` keeps SB3's update otherwise exactly (with the penalty 0 and no
clipping it computes what ``SAC.train`` computes), and SB3's replay, logger and save format.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, cast

import numpy as np
import torch
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BaseModel
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.utils import polyak_update

from hx.core.params import Flag, Num, OneOf, Rule, Settings
from hx.policies.actor_penalty import PENALTY_FORMS, actor_penalty, gaussian_head
from hx.policies.sac_state import replay_of


@dataclass
class AgentTerms(Settings):
    """What MAX's exploration SAC adds to SB3's (``policy.agent``; module docstring). ``create(None)``
    gives these defaults, MAX's; :meth:`sb3` none of them.

    Attributes:
        normalize_states: the agent reads states normalized with the dynamics model's normalizer
            (MAX); False: raw env states (SB3's default).
        policy_penalty: weight of the actor penalty ``mean(m^2) + mean(l^2)`` in the actor's loss
            (MAX: 1e-3); 0 switches it off.
        penalty_form: what the penalty reads: ``"max"`` ``tanh(mu)`` and MAX's rescaled log-std
            (MAX's ``sac.py``), ``"pre_tanh"`` the pre-tanh mean and SB3's clamped log-std.
        grad_clip: clip every gradient element of actor and critics to ``[-grad_clip, grad_clip]``
            (MAX: 5); None: no clipping.
    """

    normalize_states: bool = True
    policy_penalty: float = 1e-3
    penalty_form: str = "max"
    grad_clip: float | None = 5.0

    GROUP = "policy.agent"
    PARAMS: ClassVar[Mapping[str, Rule]] = {"normalize_states": Flag(), "policy_penalty": Num(low=0, closed=True),
              "penalty_form": OneOf(*PENALTY_FORMS), "grad_clip": Num(low=0, optional=True)}

    @classmethod
    def sb3(cls) -> AgentTerms:
        """None of the three: SB3's SAC as it is (conf/policy/agent/sb3.yaml)."""
        return cls(normalize_states=False, policy_penalty=0.0, grad_clip=None)

    def sac_kwargs(self) -> dict[str, Any]:
        """Arguments of :func:`hx.policies.sac_agent.make_sac` that build this agent."""
        return {"cls": ExploreSAC, "normalized_states": self.normalize_states,
                "policy_penalty": self.policy_penalty, "penalty_form": self.penalty_form, "grad_clip": self.grad_clip}


class NormalizedStates(BaseFeaturesExtractor):
    """SB3 features extractor ``(s - mean) / std`` over a flat Box state; identity until set.

    ``mean`` and ``std`` (d,) are buffers, so they are in the policy's ``state_dict``; they are
    set from outside (:func:`set_state_normalization`), never learned.
    """

    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, observation_space: spaces.Box) -> None:
        dim = get_flattened_obs_dim(observation_space)
        super().__init__(observation_space, features_dim=dim)
        self.register_buffer("mean", torch.zeros(dim))  # (d,)
        self.register_buffer("std", torch.ones(dim))  # (d,)

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return (observations.flatten(1) - self.mean) / self.std  # (B, d)


def _normalizers(agent: SAC) -> list[NormalizedStates]:
    return [m for m in agent.policy.modules() if isinstance(m, NormalizedStates)]


def set_state_normalization(agent: SAC, mean: torch.Tensor, std: torch.Tensor) -> None:
    """Set the (d,) statistics every network of ``agent`` normalizes its states with.

    Raises:
        ValueError: if the agent was built without state normalization.
    """
    found = _normalizers(agent)
    if not found:
        raise ValueError("this SAC agent reads raw states (built without normalized_states)")
    with torch.no_grad():
        for extractor in found:
            extractor.mean.copy_(mean.detach().reshape(-1).to(extractor.mean))
            extractor.std.copy_(std.detach().reshape(-1).to(extractor.std))


def state_normalization(agent: SAC) -> tuple[torch.Tensor, torch.Tensor] | None:
    """The (d,) mean and std the actor normalizes states with, or None for raw states."""
    extractor = agent.actor.features_extractor
    if not isinstance(extractor, NormalizedStates):
        return None
    return extractor.mean.detach().clone(), extractor.std.detach().clone()


class ExploreSAC(SAC):
    """SB3's SAC with MAX's actor penalty and gradient-value clipping (module docstring, 2 and 3).

    Args:
        policy_penalty: weight of the actor penalty in the actor's loss.
        penalty_form: ``"max"`` or ``"pre_tanh"`` (:class:`AgentTerms`, hx.policies.actor_penalty).
        grad_clip: clip value of every gradient element of actor and critics; None: none.
        *args, **kwargs: SB3's SAC arguments.

    Raises:
        ValueError: for gSDE (``use_sde``) with a penalty: the penalty reads the actor's per-state
            log-std output, which gSDE does not have.
    """

    def __init__(self, *args: Any, policy_penalty: float = 0.0, penalty_form: str = "max",
                 grad_clip: float | None = None, **kwargs: Any) -> None:
        if policy_penalty > 0 and kwargs.get("use_sde"):
            raise ValueError("ExploreSAC: use_sde=True has no per-state log-std for the actor penalty; "
                             "set policy_penalty=0")
        self.policy_penalty = float(policy_penalty)
        self.penalty_form = penalty_form
        self.grad_clip = None if grad_clip is None else float(grad_clip)
        super().__init__(*args, **kwargs)

    def _optimize(self, module: BaseModel, loss: torch.Tensor) -> None:
        """One step of ``module``'s optimizer on ``loss``, its gradients clipped first when asked."""
        module.optimizer.zero_grad()
        loss.backward()
        if self.grad_clip is not None:
            torch.nn.utils.clip_grad_value_(module.parameters(), self.grad_clip, foreach=True)
        module.optimizer.step()

    def _temperature(self, log_prob: torch.Tensor, losses: list[float]) -> torch.Tensor:
        """The entropy coefficient for this step; when it is learned, one step of its optimizer."""
        if self.ent_coef_optimizer is None or self.log_ent_coef is None:
            return self.ent_coef_tensor
        coef = torch.exp(self.log_ent_coef.detach())
        loss = -(self.log_ent_coef * (log_prob + float(self.target_entropy)).detach()).mean()
        losses.append(loss.item())
        self.ent_coef_optimizer.zero_grad()
        loss.backward()
        self.ent_coef_optimizer.step()
        return coef

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """``gradient_steps`` SAC updates on minibatches of the replay (SB3's, plus the two terms)."""
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        coefs: list[float] = []
        coef_losses: list[float] = []
        actor_losses: list[float] = []
        critic_losses: list[float] = []
        penalties: list[float] = []
        for step in range(gradient_steps):
            batch = replay_of(self).sample(batch_size, env=self._vec_normalize_env)
            discounts = batch.discounts if batch.discounts is not None else self.gamma
            if self.use_sde:
                self.actor.reset_noise()
                head = None
                mu, log_std, dist_kwargs = self.actor.get_action_dist_params(batch.observations)  # (B, a) each
            else:
                head = gaussian_head(self.actor, batch.observations)
                mu, log_std, dist_kwargs = head.mu, head.log_std, {}
            actions_pi, log_prob = self.actor.action_dist.log_prob_from_params(mu, log_std, **dist_kwargs)
            log_prob = log_prob.reshape(-1, 1)  # (B, 1)
            coef = self._temperature(log_prob, coef_losses)
            coefs.append(coef.item())

            with torch.no_grad():  # the soft TD target from the target critics
                next_actions, next_log_prob = self.actor.action_log_prob(batch.next_observations)
                next_q = torch.cat(self.critic_target(batch.next_observations, next_actions), dim=1)
                next_q = next_q.min(dim=1, keepdim=True).values - coef * next_log_prob.reshape(-1, 1)
                target_q = batch.rewards + (1 - batch.dones) * discounts * next_q  # (B, 1)
            q_losses = [F.mse_loss(q, target_q) for q in self.critic(batch.observations, batch.actions)]
            critic_loss = cast(torch.Tensor, 0.5 * sum(q_losses))  # a sum of tensors
            critic_losses.append(critic_loss.item())
            self._optimize(self.critic, critic_loss)

            min_q_pi = torch.cat(self.critic(batch.observations, actions_pi), dim=1).min(dim=1, keepdim=True).values
            actor_loss = (coef * log_prob - min_q_pi).mean()
            if self.policy_penalty > 0 and head is not None:
                penalty = actor_penalty(head, self.policy_penalty, self.penalty_form)
                penalties.append(penalty.item())
                actor_loss = actor_loss + penalty
            actor_losses.append(actor_loss.item())
            self._optimize(self.actor, actor_loss)

            if step % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/ent_coef", np.mean(coefs))
        self.logger.record("train/actor_loss", np.mean(actor_losses))
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        if coef_losses:
            self.logger.record("train/ent_coef_loss", np.mean(coef_losses))
        if penalties:
            self.logger.record("train/policy_penalty", np.mean(penalties))
