"""A growable buffer of (obs, action, next_obs) transitions kept as tensors."""
from __future__ import annotations

import torch


class TransitionBuffer:
    """Transitions stored in preallocated tensors that double when full.

    Args:
        obs_dim: observation width.
        act_dim: width of the encoded action (one-hot for discrete actions).
        device: where the tensors live (the model's device, so fitting needs no copies).
    """

    def __init__(self, obs_dim: int, act_dim: int, device: torch.device | str = "cpu", capacity: int = 1024) -> None:
        self.device = torch.device(device)
        self._obs = torch.zeros(capacity, obs_dim, device=self.device)  # (C, do)
        self._act = torch.zeros(capacity, act_dim, device=self.device)  # (C, da)
        self._next = torch.zeros(capacity, obs_dim, device=self.device)  # (C, do)
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, act, next_obs) -> None:
        if self.size == self._obs.shape[0]:
            self._obs, self._act, self._next = (
                torch.cat([t, torch.zeros_like(t)]) for t in (self._obs, self._act, self._next)
            )
        i = self.size
        self._obs[i] = torch.as_tensor(obs, dtype=torch.float32)
        self._act[i] = torch.as_tensor(act, dtype=torch.float32)
        self._next[i] = torch.as_tensor(next_obs, dtype=torch.float32)
        self.size += 1

    def tensors(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Views (obs (N, do), act (N, da), next_obs (N, do)) of the stored transitions."""
        n = self.size
        return self._obs[:n], self._act[:n], self._next[:n]

    def get_state(self) -> dict:
        """The stored transitions, for a checkpoint."""
        obs, act, next_obs = self.tensors()
        return {"obs": obs.cpu().clone(), "act": act.cpu().clone(), "next_obs": next_obs.cpu().clone()}

    def set_state(self, state: dict) -> None:
        """Replace the contents with a checkpoint's (the capacity grows to fit)."""
        n = state["obs"].shape[0]
        capacity = max(n, self._obs.shape[0])
        self._obs, self._act, self._next = (
            torch.zeros(capacity, t.shape[1], device=self.device) for t in (self._obs, self._act, self._next)
        )
        self._obs[:n], self._act[:n], self._next[:n] = (state[k].to(self.device) for k in ("obs", "act", "next_obs"))
        self.size = n
