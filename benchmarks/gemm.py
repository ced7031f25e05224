"""The GEMM floor of an ensemble MLP: its matmuls, their FLOPs, and this machine's rate on them.

A training step of E stacked MLPs (``hx.models.layers.ensemble_forward``: one ``baddbmm`` per layer)
is, in matmuls, per layer ``l`` of shape (i, o) on B rows per member:

- forward ``X @ W``: (E, B, i) x (E, i, o);
- backward ``dW = X^T @ dY``: (E, i, B) x (E, B, o), and ``dX = dY @ W^T``: (E, B, o) x (E, o, i),
  except at the first layer, whose input needs no gradient.

That is ~3x the forward's FLOPs. The floor of the step is its FLOPs at the rate ``torch.matmul``
reaches on exactly these shapes and layouts (transposed views as autograd passes them), measured
here with preallocated outputs: the time the step would take if it were nothing but its GEMMs.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

Shapes = Sequence[tuple[int, int]]


@dataclass(frozen=True)
class Gemm:
    """``batch`` products of an (m, k) and a (k, n) matrix; an operand may be a transposed view."""

    batch: int
    m: int
    k: int
    n: int
    transpose_a: bool = False
    transpose_b: bool = False

    @property
    def flops(self) -> int:
        return 2 * self.batch * self.m * self.k * self.n


def forward_gemms(members: int, rows: int, shapes: Shapes) -> list[Gemm]:
    """The matmuls of E MLPs' forward pass on ``rows`` inputs each (layers ``shapes``: (in, out))."""
    return [Gemm(members, rows, i, o) for i, o in shapes]


def train_gemms(members: int, rows: int, shapes: Shapes) -> list[Gemm]:
    """The matmuls of a forward + backward pass (the input itself needs no gradient)."""
    backward = [Gemm(members, i, rows, o, transpose_a=True) for i, o in shapes]  # dW = X^T dY
    backward += [Gemm(members, rows, o, i, transpose_b=True) for i, o in shapes[1:]]  # dX = dY W^T
    return forward_gemms(members, rows, shapes) + backward


def flops(gemms: Sequence[Gemm]) -> int:
    """Total FLOPs (a multiply-add counts 2)."""
    return sum(g.flops for g in gemms)


class GemmRunner:
    """Random operands for a list of GEMMs, run back to back with ``torch.matmul`` by :meth:`run`.

    Args:
        gemms: the products.
        device: where the operands live.
    """

    def __init__(self, gemms: Sequence[Gemm], device: torch.device) -> None:
        self.gemms = list(gemms)
        self.flops = flops(self.gemms)
        self.operands = [self._operands(g, device) for g in self.gemms]

    @staticmethod
    def _operands(g: Gemm, device: torch.device) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        a = (torch.randn(g.batch, g.k, g.m, device=device).transpose(1, 2) if g.transpose_a
             else torch.randn(g.batch, g.m, g.k, device=device))  # (batch, m, k)
        b = (torch.randn(g.batch, g.n, g.k, device=device).transpose(1, 2) if g.transpose_b
             else torch.randn(g.batch, g.k, g.n, device=device))  # (batch, k, n)
        return a, b, torch.empty(g.batch, g.m, g.n, device=device)

    def run(self) -> None:
        """Every product once."""
        for a, b, out in self.operands:
            torch.matmul(a, b, out=out)


def square_runner(n: int, device: torch.device) -> GemmRunner:
    """One (n, n) x (n, n) product: the machine's best-case dense fp32 rate."""
    return GemmRunner([Gemm(1, n, n, n)], device)
