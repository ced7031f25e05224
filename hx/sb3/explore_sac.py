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
   (hx.sb3.actor_penalty).
3. **Gradient values clipped** at ``grad_clip`` (MAX: 5) on the actor and the critics before each
   optimizer step.

MAX's agent is SAC v1 (a state-value network and its target); SB3's is SAC v2 (target critics, no
value network). :class:`ExploreSAC` keeps SB3's update otherwise: with the penalty 0 and no clipping
it computes what ``SAC.train`` computes, to floating-point rounding (tests/test_sac_update_equality.py),
and it keeps SB3's replay, logger and save format. It computes it with fewer, larger operations: the
twin critics and their targets batched (``batched_critics``, hx.sb3.batched_critic; their
one-output layer in hx.sb3.q_head's layouts), the critics frozen where the actor's loss is
differentiated (SB3 computes their weight gradients there and discards them; the gradient of their
first layer's input is computed for the action columns only), the actor's squashed sample without
a ``Normal`` object, the clipping and the target update as foreach kernels, and the losses read once
per ``train`` instead of once per step.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch
from gymnasium import spaces
from stable_baselines3 import SAC
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.utils import polyak_update

from hx.core.params import Settings
from hx.sb3.actor_penalty import GaussianHead, actor_penalty, gaussian_head, squashed_sample
from hx.sb3.batched_critic import stacked_q
from hx.sb3.eager_sac import EagerSAC
from hx.sb3.sac_settings import AgentTermsContract
from hx.sb3.sac_state import replay_of


@dataclass
class AgentTerms(Settings, AgentTermsContract):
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
        batched_critics: the twin critics and their targets as one batched module
            (hx.sb3.batched_critic: the same functions, fewer and larger products); False:
            SB3's separate critic MLPs. Not a term of MAX's: how the update is computed.

    Their rules are its contract's (:class:`hx.sb3.sac_settings.AgentTermsContract`).
    """

    normalize_states: bool = True
    policy_penalty: float = 1e-3
    penalty_form: str = "max"
    grad_clip: float | None = 5.0
    batched_critics: bool = True

    @classmethod
    def sb3(cls) -> AgentTerms:
        """None of the three: SB3's SAC as it is (conf/policy/agent/sb3.yaml), its critics batched."""
        return cls(normalize_states=False, policy_penalty=0.0, grad_clip=None)

    def sac_kwargs(self) -> dict[str, Any]:
        """Arguments of :func:`hx.sb3.sac_agent.make_sac` that build this agent."""
        return {"cls": ExploreSAC, "normalized_states": self.normalize_states, "batched_critics": self.batched_critics,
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


Params = tuple[list[torch.Tensor], list[torch.Tensor]]  # the actor's and the critics' parameters


class ExploreSAC(EagerSAC):
    """SB3's SAC (with hx's Adam: :class:`hx.sb3.eager_sac.EagerSAC`) plus MAX's actor penalty and
    gradient-value clipping (module docstring, 2 and 3).

    Args:
        policy_penalty: weight of the actor penalty in the actor's loss.
        penalty_form: ``"max"`` or ``"pre_tanh"`` (:class:`AgentTerms`, hx.sb3.actor_penalty).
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

    def _optimize(self, optimizer: torch.optim.Optimizer, loss: torch.Tensor, params: list[torch.Tensor]) -> None:
        """One step of ``optimizer`` on ``loss``; the gradients of ``params`` clipped first when asked."""
        optimizer.zero_grad()
        loss.backward()
        if self.grad_clip is not None:  # clip_grad_value_'s two foreach kernels, without its grouping per call
            grads = [p.grad for p in params if p.grad is not None]
            torch._foreach_clamp_min_(grads, -self.grad_clip)
            torch._foreach_clamp_max_(grads, self.grad_clip)
        optimizer.step()

    def _sample(self, obs: torch.Tensor) -> tuple[GaussianHead | None, torch.Tensor, torch.Tensor]:
        """The actor's Gaussian on ``obs`` (None under gSDE), a squashed sample (B, a), its log-density (B, 1)."""
        if self.use_sde:
            actions, log_prob = self.actor.action_log_prob(obs)
            return None, actions, log_prob.reshape(-1, 1)
        head = gaussian_head(self.actor, obs)
        return (head, *squashed_sample(head))

    def _temperature(self, log_prob: torch.Tensor, log: LossLog) -> torch.Tensor:
        """The entropy coefficient for this step; when it is learned, one step of its optimizer."""
        if self.ent_coef_optimizer is None or self.log_ent_coef is None:
            return self.ent_coef_tensor
        coef = torch.exp(self.log_ent_coef.detach())
        loss = -(self.log_ent_coef * (log_prob + float(self.target_entropy)).detach()).mean()
        log.add("ent_coef_loss", loss)
        self.ent_coef_optimizer.zero_grad()
        loss.backward()
        self.ent_coef_optimizer.step()
        return coef

    def _update(self, batch: ReplayBufferSamples, params: Params, log: LossLog) -> None:
        """One SAC update on ``batch``: what SB3's ``SAC.train`` computes per step, plus the two terms."""
        discounts = batch.discounts if batch.discounts is not None else self.gamma
        if self.use_sde:
            self.actor.reset_noise()
        head, actions_pi, log_prob = self._sample(batch.observations)  # (B, a), (B, 1)
        coef = self._temperature(log_prob, log)
        log.add("ent_coef", coef)

        with torch.no_grad():  # the soft TD target from the target critics
            _, next_actions, next_log_prob = self._sample(batch.next_observations)
            next_q = stacked_q(self.critic_target, batch.next_observations, next_actions).min(dim=0).values  # (B, 1)
            target_q = batch.rewards + (1 - batch.dones) * discounts * (next_q - coef * next_log_prob)  # (B, 1)
        q = stacked_q(self.critic, batch.observations, batch.actions)  # (n, B, 1)
        critic_loss = 0.5 * (q - target_q).square().mean(dim=(1, 2)).sum()  # SB3's 0.5 * sum of the critics' MSEs
        log.add("critic_loss", critic_loss)
        self._optimize(self.critic.optimizer, critic_loss, params[1])

        # Q of the actor's actions by the critics just stepped; frozen: SB3 computes their weights'
        # gradients here too and discards them at the next critic step, so they are skipped
        min_q_pi = stacked_q(self.critic, batch.observations, actions_pi, frozen=True).min(dim=0).values
        actor_loss = (coef * log_prob - min_q_pi).mean()
        if self.policy_penalty > 0 and head is not None:
            penalty = actor_penalty(head, self.policy_penalty, self.penalty_form)
            log.add("policy_penalty", penalty)
            actor_loss = actor_loss + penalty
        log.add("actor_loss", actor_loss)
        self._optimize(self.actor.optimizer, actor_loss, params[0])

    def _update_targets(self, critic: list[torch.Tensor], target: list[torch.Tensor]) -> None:
        """SB3's ``polyak_update`` of the target critics, ``t <- (1 - tau) t + tau c``, in two foreach kernels."""
        with torch.no_grad():
            torch._foreach_mul_(target, 1 - self.tau)
            torch._foreach_add_(target, critic, alpha=self.tau)
        if self.batch_norm_stats:
            polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        """``gradient_steps`` SAC updates on minibatches of the replay (SB3's, plus the two terms)."""
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        params: Params = ([*self.actor.parameters()], [*self.critic.parameters()])  # (actor's, critics')
        target: list[torch.Tensor] = [*self.critic_target.parameters()]
        replay, log = replay_of(self), LossLog()
        for step in range(gradient_steps):
            self._update(replay.sample(batch_size, env=self._vec_normalize_env), params, log)
            if step % self.target_update_interval == 0:
                self._update_targets(params[1], target)
        self._n_updates += gradient_steps
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for key, value in log.means().items():
            self.logger.record(f"train/{key}", value)


class LossLog:
    """The losses of one ``train`` call as 0-d tensors, turned into numbers once at its end (no
    ``.item()`` per step: on a GPU each one would wait for the step's kernels)."""

    def __init__(self) -> None:
        self.values: dict[str, list[torch.Tensor]] = {}

    def add(self, key: str, value: torch.Tensor) -> None:
        self.values.setdefault(key, []).append(value.detach().reshape(()))

    def means(self) -> dict[str, float]:
        """``{key: mean}`` in SB3's order of its records (float64 means, as SB3's ``np.mean``)."""
        order = ("ent_coef", "actor_loss", "critic_loss", "ent_coef_loss", "policy_penalty")
        return {k: torch.stack(self.values[k]).double().mean().item() for k in order if k in self.values}
