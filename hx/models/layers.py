"""Batched ensemble MLP math: E members as one tensor dimension, one ``baddbmm`` per layer.

Weights are stored stacked, ``W: (E, in, out)`` and ``b: (E, 1, out)``, so that all members run in
one batched matmul (the mbrl-lib / MAX layout). The same function runs the static ensembles and the
weights that the generator produces.
"""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence

import torch
import torch.nn.functional as F
from torch import nn

Weights = Sequence[tuple[torch.Tensor, torch.Tensor | None]]


def swish(x: torch.Tensor) -> torch.Tensor:
    """Swish ``x * sigmoid(x)`` (MAX's activation; identical to SiLU)."""
    return F.silu(x)


ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "tanh": torch.tanh,
    "relu": torch.relu,
    "swish": swish,
    "leaky_relu": F.leaky_relu,  # slope 0.01, torch's default (the authors' target nets and generators)
}


# Activations applied in place to the fresh output of each layer's baddbmm: one (E, B, out) tensor
# less to allocate (and, on a CPU, to page in) per hidden layer. Autograd allows it: baddbmm's
# backward does not read its output, and relu's and tanh's backward read only theirs. Swish's reads
# its input, so it stays out of place. Leaky ReLU's (positive slope) reads its output's sign.
INPLACE_ACTIVATIONS: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {
    "tanh": torch.tanh_,
    "relu": torch.relu_,
    "leaky_relu": F.leaky_relu_,
}


def get_activation(name: str) -> Callable[[torch.Tensor], torch.Tensor]:
    """Look an activation up by name.

    Raises:
        ValueError: if ``name`` is not one of :data:`ACTIVATIONS`.
    """
    try:
        return ACTIVATIONS[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"activation must be one of {sorted(ACTIVATIONS)}, got {name!r}"
        ) from None


def ensemble_forward(x: torch.Tensor, weights: Weights, activation: str) -> torch.Tensor:
    """Run E MLPs at once.

    Args:
        x: (E, B, in) inputs, one batch per member (an expanded (B, in) tensor is fine).
        weights: per layer ``(W: (E, in, out), b: (E, 1, out) or None)``; None: a layer without bias.
        activation: name of the hidden activation; none is applied after the last layer.

    Returns:
        (E, B, out) outputs.
    """
    act = INPLACE_ACTIVATIONS.get(activation) or get_activation(activation)
    last = len(weights) - 1
    for i, (w, b) in enumerate(weights):
        x = torch.bmm(x, w) if b is None else torch.baddbmm(b, x, w)  # (E, B, out)
        if i < last:
            x = act(x)
    return x


def layer_dims(in_dim: int, hidden_sizes: Sequence[int], out_dim: int) -> list[tuple[int, int]]:
    """``[(in, h1), (h1, h2), ..., (hk, out)]``: the (in, out) shape of every layer."""
    dims = [in_dim, *hidden_sizes, out_dim]
    return list(itertools.pairwise(dims))


def init_linear_(w: torch.Tensor, b: torch.Tensor | None) -> None:
    """In place, like ``nn.Linear``: W and b (when there is one) uniform in +-1/sqrt(fan_in); w: (..., in, out)."""
    bound = 1.0 / math.sqrt(w.shape[-2])
    with torch.no_grad():
        w.uniform_(-bound, bound)
        if b is not None:
            b.uniform_(-bound, bound)


def init_orthogonal_(w: torch.Tensor) -> None:
    """In place, ``torch.nn.init.orthogonal_`` on each (in, out) matrix of a stack ``w: (..., in, out)``
    (the authors' ``orthogonal_init`` of their generators): a square matrix has ``W^T W = I``, a
    rectangular one orthonormal rows or columns, whichever are fewer."""
    with torch.no_grad():
        for mat in w.view(-1, *w.shape[-2:]):  # views: orthogonal_ fills w itself
            torch.nn.init.orthogonal_(mat)




def init_max_(w: torch.Tensor, b: torch.Tensor, activation: str, output: bool) -> None:
    """In place, as MAX's ``EnsembleDenseLayer`` [max]: every member's hidden weights Xavier-uniform
    (swish) or Kaiming-normal (relu, tanh), the linear output layer's Xavier-normal, biases zero;
    w: (E, in, out), the fans of each member's (in, out) matrix."""
    fan_in, fan_out = w.shape[-2], w.shape[-1]
    with torch.no_grad():
        if output:
            w.normal_(0.0, math.sqrt(2.0 / (fan_in + fan_out)))
        elif activation == "swish":
            bound = math.sqrt(6.0 / (fan_in + fan_out))
            w.uniform_(-bound, bound)
        else:  # torch's kaiming_normal_ on an (in, out) matrix takes its fan_in from dim 1
            w.normal_(0.0, math.sqrt(2.0 / fan_out))
        b.zero_()


def init_layers_(layers, init: str, activation: str) -> None:
    """Re-initialize ``[(W: (E, in, out), b: (E, 1, out)), ...]`` in place: ``"torch"`` as
    ``nn.Linear`` does, ``"max"`` as MAX's ensemble does (:func:`init_max_`)."""
    layers = list(layers)
    for k, (w, b) in enumerate(layers):
        if init == "max":
            init_max_(w, b, activation, output=k == len(layers) - 1)
        else:
            init_linear_(w, b)


def make_ensemble_params(
    members: int, shapes: Sequence[tuple[int, int]], device: torch.device | str | None = None
) -> tuple[nn.ParameterList, nn.ParameterList]:
    """Stacked, ``nn.Linear``-initialized parameters of ``members`` MLPs of the given layer shapes.

    Returns:
        ``(weights, biases)``: parameter lists of ``(E, in, out)`` and ``(E, 1, out)`` tensors.
    """
    ws, bs = nn.ParameterList(), nn.ParameterList()
    for fan_in, fan_out in shapes:
        w = torch.empty(members, fan_in, fan_out, device=device)  # (E, in, out)
        b = torch.empty(members, 1, fan_out, device=device)  # (E, 1, out)
        init_linear_(w, b)
        ws.append(nn.Parameter(w))
        bs.append(nn.Parameter(b))
    return ws, bs
