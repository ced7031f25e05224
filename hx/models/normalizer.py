"""Per-dimension standardization whose statistics live in buffers (so ``state_dict`` holds them)."""
from __future__ import annotations

import torch
from torch import nn


class Standardizer(nn.Module):
    """``(x - mean) / std`` per dimension, with statistics frozen between calls to :meth:`fit`.

    Before the first ``fit`` it is the identity (mean 0, std 1). The models call ``fit`` on the whole
    replay buffer at every refit [max: statistics over the buffer, frozen at each fit].

    Args:
        dim: number of dimensions.
        min_std: lower clamp of the standard deviation (constant dimensions).
        device: where the buffers live.
    """

    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, dim: int, min_std: float = 1e-6, device: torch.device | str | None = None):
        super().__init__()
        self.dim = dim
        self.min_std = min_std
        self.register_buffer("mean", torch.zeros(dim, device=device))  # (dim,)
        self.register_buffer("std", torch.ones(dim, device=device))  # (dim,)

    @torch.no_grad()
    def fit(self, x: torch.Tensor) -> None:
        """Recompute mean and (population) std from all of ``x: (N, dim)``, in place."""
        if x.ndim != 2 or x.shape[1] != self.dim or x.shape[0] == 0:
            raise ValueError(f"Standardizer.fit expects x of shape (N>=1, {self.dim}), got {tuple(x.shape)}")
        x = x.to(self.mean)
        self.mean.copy_(x.mean(0))
        self.std.copy_(x.std(0, correction=0).clamp_min(self.min_std))

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        """(..., dim) env units -> (..., dim) standardized."""
        return (x - self.mean) / self.std

    def denormalize(self, x: torch.Tensor) -> torch.Tensor:
        """(..., dim) standardized -> (..., dim) env units."""
        return x * self.std + self.mean

    def extra_repr(self) -> str:
        return f"dim={self.dim}, min_std={self.min_std}"
