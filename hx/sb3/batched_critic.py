"""SAC's twin critics as one batched module: stacked weights, one ``baddbmm`` per layer.

SB3's :class:`~stable_baselines3.common.policies.ContinuousCritic` holds ``n_critics`` separate Q
MLPs, so every layer of every critic is a product (and a bias add, an activation, their backward)
of its own. :class:`BatchedCritic` computes the same functions with the critics as one tensor
dimension, as the dynamics ensemble batches its members (``hx.models.layers``): layer ``l`` is
``W_l: (n, in, out)`` and ``b_l: (n, 1, out)``, and all critics run in one batched product per
layer; the last, one output per critic, is hx.sb3.q_head's (a ``baddbmm`` too, laid out as the
CPU's fast kernels take it).

It stays an SB3 critic: ``forward(obs, actions)`` returns one (B, 1) tensor per critic and
``q1_forward`` the first, so SB3's policy, its target copy, ``save`` / ``load`` (the zip names
:class:`BatchedCriticPolicy` as its policy class) and hx's checkpoints work unchanged. Built under
the same seed, its weights are those SB3's critics would have had: it draws them as SB3 does, one
``nn.Linear`` per layer and critic in ``create_mlp``'s order, and stacks them.
"""
from __future__ import annotations

from collections.abc import Iterator

import torch
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel, ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.sac.policies import SACPolicy
from torch import nn

from hx.models.layers import INPLACE_ACTIVATIONS, ensemble_forward, layer_dims
from hx.sb3.q_head import q_head

# SB3's activation classes by the name hx.models.layers knows them by.
ACTIVATION_NAMES: dict[type[nn.Module], str] = {nn.ReLU: "relu", nn.Tanh: "tanh", nn.LeakyReLU: "leaky_relu"}


class BatchedCritic(ContinuousCritic):
    """``n_critics`` Q MLPs ``Q_i(s, a)`` with stacked weights; SB3's ContinuousCritic arguments.

    Raises:
        ValueError: for an activation other than ReLU, Tanh or LeakyReLU (with its default slope).
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Box, net_arch: list[int],
                 features_extractor: BaseFeaturesExtractor, features_dim: int,
                 activation_fn: type[nn.Module] = nn.ReLU, normalize_images: bool = True, n_critics: int = 2,
                 share_features_extractor: bool = True) -> None:
        # BaseModel's constructor, not ContinuousCritic's: that one would build the separate MLPs.
        BaseModel.__init__(self, observation_space, action_space, features_extractor=features_extractor,
                           normalize_images=normalize_images)
        if activation_fn not in ACTIVATION_NAMES:
            raise ValueError(f"BatchedCritic: activation_fn={activation_fn.__name__} is not supported; "
                             f"expected one of {sorted(c.__name__ for c in ACTIVATION_NAMES)}")
        self.activation = ACTIVATION_NAMES[activation_fn]
        self.share_features_extractor = share_features_extractor
        self.n_critics = n_critics
        self.q_networks: list[nn.Module] = []  # SB3's separate MLPs: none here
        dims = layer_dims(features_dim + get_action_dim(self.action_space), net_arch, 1)
        drawn = [[nn.Linear(i, o) for i, o in dims] for _ in range(n_critics)]  # SB3's draws, in its order
        self.weights = nn.ParameterList(  # W_l: (n, in, out)
            nn.Parameter(torch.stack([critic[k].weight.detach().T for critic in drawn]).contiguous())
            for k in range(len(dims)))
        self.biases = nn.ParameterList(  # b_l: (n, 1, out)
            nn.Parameter(torch.stack([critic[k].bias.detach()[None] for critic in drawn]))
            for k in range(len(dims)))

    def _layers(self, frozen: bool) -> Iterator[tuple[torch.Tensor, torch.Tensor]]:
        for w, b in zip(self.weights, self.biases, strict=True):
            yield (w.detach(), b.detach()) if frozen else (w, b)

    def _mlp(self, x: torch.Tensor, layers: list[tuple[torch.Tensor, torch.Tensor]]) -> torch.Tensor:
        """(m, B, 1) from (m, B, in): the hidden layers batched, each activated, then the Q head."""
        *hidden, (w, b) = layers
        if hidden:
            x = INPLACE_ACTIVATIONS[self.activation](ensemble_forward(x, hidden, self.activation))
        return q_head(x, w, b)

    def q_values(self, obs: torch.Tensor, actions: torch.Tensor, *, frozen: bool = False) -> torch.Tensor:
        """(n, B, 1): every critic's Q of the B pairs. ``frozen``: no gradient reaches the critics'
        weights (it still reaches ``actions``), as when the actor's loss is differentiated."""
        with torch.set_grad_enabled(torch.is_grad_enabled() and not self.share_features_extractor):
            features = self.extract_features(obs, self.features_extractor)  # (B, d)
        layers, n = list(self._layers(frozen)), self.n_critics
        if frozen and len(layers) > 1 and not features.requires_grad:
            # Only the actions get a gradient: the first layer as its state part, without one, plus
            # its action part, so that its backward is a product over the a action columns alone.
            (w, b), d = layers[0], features.shape[1]
            with torch.no_grad():
                state_part = torch.baddbmm(b, features.expand(n, *features.shape), w[:, :d])  # (n, B, h)
            first = torch.baddbmm(state_part, actions.expand(n, *actions.shape), w[:, d:])  # (n, B, h)
            return self._mlp(INPLACE_ACTIVATIONS[self.activation](first), layers[1:])
        x = torch.cat([features, actions], dim=1)  # (B, d + a)
        return self._mlp(x.expand(n, *x.shape), layers)

    def forward(self, obs: torch.Tensor, actions: torch.Tensor) -> tuple[torch.Tensor, ...]:
        return tuple(self.q_values(obs, actions).unbind(0))  # n of (B, 1)

    def q1_forward(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            features = self.extract_features(obs, self.features_extractor)
        x = torch.cat([features, actions], dim=1)[None]  # (1, B, d + a)
        first = [(w[:1], b[:1]) for w, b in self._layers(frozen=False)]
        return self._mlp(x, first)[0]  # (B, 1)


class BatchedCriticPolicy(SACPolicy):
    """SB3's SAC policy (``MlpPolicy``) whose critic and target critic are :class:`BatchedCritic`."""

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return BatchedCritic(**critic_kwargs).to(self.device)


def stacked_q(critic: ContinuousCritic, obs: torch.Tensor, actions: torch.Tensor, *,
              frozen: bool = False) -> torch.Tensor:
    """(n, B, 1): the Q values of any SB3 critic, batched or SB3's own (``frozen``: as
    :meth:`BatchedCritic.q_values`; SB3's critics are frozen by switching their gradients off)."""
    if isinstance(critic, BatchedCritic):
        return critic.q_values(obs, actions, frozen=frozen)
    if not frozen:
        return torch.stack(critic(obs, actions))
    params = [p for p in critic.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        return torch.stack(critic(obs, actions))
    finally:
        for p in params:
            p.requires_grad_(True)
