"""The batched critics' one-output layer (hx.sb3.q_head) is ``x @ w + b`` with its exact gradients."""
from __future__ import annotations

import pytest
import torch

from hx.sb3.q_head import q_head


def _operands(n=2, rows=5, h=4):
    g = torch.Generator().manual_seed(0)
    x = torch.randn(n, rows, h, generator=g, dtype=torch.float64, requires_grad=True)
    w = torch.randn(n, h, 1, generator=g, dtype=torch.float64)
    b = torch.randn(n, 1, 1, generator=g, dtype=torch.float64)
    return x, w, b


@pytest.mark.parametrize("expanded", [False, True], ids=["batch-per-critic", "one-batch-expanded"])
def test_the_head_is_baddbmm_in_value_and_its_gradients_pass_gradcheck(expanded):
    x, w, b = _operands()
    w.requires_grad_(True)
    b.requires_grad_(True)
    if expanded:  # the critics' input when they have no hidden layer: one (B, d) batch for all
        x = x[0].detach().requires_grad_(True)
        head = lambda x, w, b: q_head(x.expand(2, *x.shape), w, b)  # noqa: E731
        base = lambda x, w, b: torch.baddbmm(b, x.expand(2, *x.shape), w)  # noqa: E731
    else:
        head = q_head
        base = lambda x, w, b: torch.baddbmm(b, x, w)  # noqa: E731
    assert torch.allclose(head(x, w, b), base(x, w, b), rtol=0, atol=1e-12)
    assert torch.autograd.gradcheck(head, (x, w, b))


def test_a_frozen_head_passes_the_gradient_to_its_input_only():
    x, w, b = _operands()
    q_head(x, w, b).square().sum().backward()
    want = torch.autograd.grad(torch.baddbmm(b, x, w).square().sum(), x)[0]
    assert torch.allclose(x.grad, want, rtol=0, atol=1e-12)
    assert w.grad is None and b.grad is None


def test_a_weight_with_more_than_one_output_is_refused():
    x, _, b = _operands()
    with pytest.raises(ValueError, match=r"w has 3 output columns \(shape \(2, 4, 3\)\); expected 1"):
        q_head(x, torch.zeros(2, 4, 3, dtype=torch.float64), b)
