"""The batched critics' last layer, one output per critic, with the products laid out as torch's
CPU kernels take them fastest.

The layer is ``q = x @ w + b`` for n critics at once: ``x`` (n, B, h), ``w`` (n, h, 1), ``b``
(n, 1, 1). As a ``baddbmm`` on the contiguous (n, h, 1) weight, torch 2.13's CPU batched product
takes a slow path for a one-column operand: at n = 2, B = h = 256 on one thread the forward took
about 180 us and its backward's ``dW = x^T dY`` about 220 us, where the same products through a
(n, 1, h) view, or with ``dY^T`` as the left operand, take 20-40 us (docs/benchmarks.md, "The
critics' one-output layer"). :class:`QHead` computes the same layer and the same gradients:

- forward ``baddbmm(b, x, w)`` with ``w`` passed as the transposed view of its (n, 1, h) storage;
- ``dX = dY w^T`` as ``dY * w``: a product over one column is one multiplication per element;
- ``dW = x^T dY`` as ``(dY^T x)^T`` with ``dY^T`` (n, 1, B);
- ``db`` the sum of ``dY`` over the batch.

Only the order of the floating-point additions inside the products can differ from ``baddbmm``'s.
"""
from __future__ import annotations

from typing import Any

import torch


class QHead(torch.autograd.Function):
    """``x @ w + b``: (n, B, h) x (n, h, 1) + (n, 1, 1) -> (n, B, 1) (module docstring). ``x`` may be
    an expanded tensor; gradients are computed for the inputs that require them."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        n, _, h = x.shape
        ctx.save_for_backward(x, w)
        return torch.baddbmm(b, x, w.reshape(n, 1, h).transpose(1, 2))  # (n, B, 1)

    @staticmethod
    def backward(ctx: Any, dy: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        x, w = ctx.saved_tensors
        n, rows, h = x.shape
        dx = dy * w.reshape(n, 1, h) if ctx.needs_input_grad[0] else None  # (n, B, h)
        dw = torch.bmm(dy.reshape(n, 1, rows), x).reshape(n, h, 1) if ctx.needs_input_grad[1] else None
        db = dy.sum(dim=1, keepdim=True) if ctx.needs_input_grad[2] else None  # (n, 1, 1)
        return dx, dw, db


def q_head(x: torch.Tensor, w: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(n, B, 1): :class:`QHead` of ``x`` (n, B, h), ``w`` (n, h, 1), ``b`` (n, 1, 1).

    Raises:
        ValueError: if ``w`` has more than one output column.
    """
    if w.shape[-1] != 1:
        raise ValueError(f"q_head: w has {w.shape[-1]} output columns (shape {tuple(w.shape)}); expected 1")
    return QHead.apply(x, w, b)
