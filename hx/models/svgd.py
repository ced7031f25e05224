"""The SVGD direction in function space, for m models evaluated on the same minibatch."""
from __future__ import annotations

import math

import torch

from hx.models.contracts import BANDWIDTHS, KERNELS  # the names, written with the generator's contract

MIN_BANDWIDTH = 1e-8  # guard of the median bandwidth: identical models give h = 0
# The kernel's bandwidth h from the median squared distance: "median" (hx's rule, h = median) or
# "median_log" (the authors' kernels.py, batch_rbf_xy: h = median / log m).


def bandwidth_from_median(median: torch.Tensor, m: int, rule: str) -> torch.Tensor:
    """The bandwidth of ``rule`` (one of :data:`BANDWIDTHS`) from the median squared distance of m
    particles (any shape), guarded below by :data:`MIN_BANDWIDTH`; ``median_log`` divides by
    ``log m`` (m >= 2; with one particle there is nothing to divide and h is the median)."""
    if rule == "median_log":
        median = median / math.log(m) if m >= 2 else median
    elif rule != "median":
        raise ValueError(f"bandwidth must be one of {BANDWIDTHS}, got {rule!r}")
    return median.clamp_min(MIN_BANDWIDTH)


def pairwise_sq_dists(flat: torch.Tensor) -> torch.Tensor:
    """(m, D) -> (m, m) squared Euclidean distances from the Gram matrix (far cheaper than cdist)."""
    gram = flat @ flat.T  # (m, m)
    sq = gram.diagonal()  # (m,)
    return (sq[:, None] + sq[None, :] - 2.0 * gram).clamp_min(0.0)


def median_offdiag(d: torch.Tensor) -> torch.Tensor:
    """Median of the m(m-1)/2 distinct off-diagonal entries of a symmetric (m, m) matrix."""
    m = d.shape[0]
    if m < 2:
        return d.new_ones(())
    iu = torch.triu_indices(m, m, offset=1, device=d.device)
    return d[iu[0], iu[1]].median()


def svgd_direction(f: torch.Tensor, y: torch.Tensor, repulsion: float, likelihood_scale: float,
                   bandwidth: str = "median") -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """SVGD update direction of every model's predictions (main text eq. 4, docs/methods.md section 1).

    ``log p_i = -beta * mean_{l, k} (f_i(x_l)_k - y_lk)^2``;
    ``d_ij = (1/n) sum_l ||f_i(x_l) - f_j(x_l)||^2``; ``K_ij = exp(-d_ij / h)`` with h the median
    off-diagonal d (over log m with ``bandwidth="median_log"``; detached, >= 1e-8);
    ``phi_i = (1/m) sum_j [K_ij grad_{f_j} log p_j +
    alpha grad_{f_j} K_ij]``, where ``sum_j grad_{f_j} K_ij = (2/(n h)) sum_j K_ij (f_i - f_j)``
    points from the others towards f_i: it pushes the models apart.

    Args:
        f: (m, n, d) detached predictions of m models on the same n inputs.
        y: (n, d) targets.
        repulsion: alpha; 0 switches the repulsive term off.
        likelihood_scale: beta.
        bandwidth: the bandwidth rule, one of :data:`BANDWIDTHS`.

    Returns:
        ``(phi: (m, n, d), info)``: the ascent direction, and detached scalars ``loss`` (mean MSE of
        the models), ``bandwidth`` (h) and ``repulsion_ratio`` (|repulsive| / |driving| term).
    """
    _m, n, d = f.shape
    resid = f - y  # (m, n, d)
    grad_logp = (-2.0 * likelihood_scale / (n * d)) * resid  # (m, n, d) grad_{f_j} log p_j
    phi, info = svgd_from_score(f, grad_logp, repulsion, bandwidth=bandwidth)
    info["loss"] = resid.pow(2).mean()
    return phi, info




def svgd_from_score(
    f: torch.Tensor, score: torch.Tensor, repulsion: float, kernel: str = "joint", bandwidth: str = "median"
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The SVGD direction of m particles f given the score ``grad_f log p`` at each of them.

    ``phi_i = (1/m) sum_j [K_ij score_j + alpha grad_{f_j} K_ij]`` with an RBF kernel on the
    particles' predictions and the median bandwidth (``bandwidth``: one of :data:`BANDWIDTHS`).
    ``kernel="joint"``: one kernel on the whole
    function, ``d_ij = (1/n) sum_l ||f_i(x_l) - f_j(x_l)||^2`` (as :func:`svgd_direction`).
    ``kernel="pointwise"``: one kernel per point l on ``||f_i(x_l) - f_j(x_l)||^2`` with its own
    median bandwidth, so each point's d outputs are moved by SVGD in d dimensions instead of n*d,
    where a handful of particles keep far more of the target's spread (docs/methods.md section 1).

    Args:
        f: (m, n, d) detached predictions of m models on the same n points.
        score: (m, n, d) the log density's gradient at each model's predictions.
        repulsion: alpha; 0 switches the repulsive term off.
        kernel: ``"joint"`` or ``"pointwise"``.
        bandwidth: ``"median"`` or ``"median_log"`` (:func:`bandwidth_from_median`).

    Returns:
        ``(phi: (m, n, d), info)`` with detached ``bandwidth`` (the mean over points for
        ``pointwise``) and, when alpha > 0, ``repulsion_ratio`` (|repulsive| / |driving| term).
    """
    if kernel == "pointwise":
        return _pointwise(f, score, repulsion, bandwidth)
    if kernel != "joint":
        raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    m, n, d = f.shape
    flat = f.reshape(m, n * d)  # (m, n*d)
    dist = pairwise_sq_dists(flat) / n  # (m, m) d_ij
    h = bandwidth_from_median(median_offdiag(dist), m, bandwidth)  # ()
    gram = torch.exp(-dist / h)  # (m, m) the kernel's values
    drive = (gram @ score.reshape(m, n * d)) / m  # (m, n*d)
    phi = drive
    info = {"bandwidth": h}
    if repulsion > 0:
        rep = (2.0 / (n * h)) * (gram.sum(1, keepdim=True) * flat - gram @ flat)  # (m, n*d)
        rep = (repulsion / m) * rep
        phi = drive + rep
        info["repulsion_ratio"] = rep.norm() / drive.norm().clamp_min(1e-30)
    return phi.reshape(m, n, d), info


def _pointwise(
    f: torch.Tensor, score: torch.Tensor, repulsion: float, bandwidth: str
) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """:func:`svgd_from_score` with one kernel per point: (n, m, m) kernels, batched over points."""
    m, n, _d = f.shape
    fp, sp = f.transpose(0, 1), score.transpose(0, 1)  # (n, m, d)
    gram = fp @ fp.transpose(1, 2)  # (n, m, m)
    sq = gram.diagonal(dim1=1, dim2=2)  # (n, m)
    dist = (sq[:, :, None] + sq[:, None, :] - 2.0 * gram).clamp_min(0.0)  # (n, m, m)
    if m < 2:
        h = dist.new_ones(n)
    else:
        iu = torch.triu_indices(m, m, offset=1, device=f.device)
        h = bandwidth_from_median(dist[:, iu[0], iu[1]].median(dim=1).values, m, bandwidth)  # (n,)
    kernel = torch.exp(-dist / h[:, None, None])  # (n, m, m)
    drive = (kernel @ sp) / m  # (n, m, d)
    phi = drive
    info = {"bandwidth": h.mean()}
    if repulsion > 0:
        rep = (2.0 / h[:, None, None]) * (kernel.sum(2, keepdim=True) * fp - kernel @ fp)  # (n, m, d)
        rep = (repulsion / m) * rep
        phi = drive + rep
        info["repulsion_ratio"] = rep.norm() / drive.norm().clamp_min(1e-30)
    return phi.transpose(0, 1), info


PAIRED_FORMS = ("authors", "repel")


def paired_direction(fa: torch.Tensor, fb: torch.Tensor, y: torch.Tensor, repulsion: float, likelihood_scale: float, *,
                     form: str = "authors", bandwidth: str = "median") -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
    """The direction of the authors' ``svgd_batch_values`` for the trained draw B.

    Per batch position l, a kernel between the reference draw A and B, ``K_l(i, j) = exp(-||A_i(l)
    - B_j(l)||^2 / h_l)`` (``h_l`` from the median over all m^2 pairs (i, j), :func:`bandwidth_from_median`),
    the score of the elementwise squared error ``score_i = -2 beta (B_i - y_i)``, and

    - ``form="authors"`` (what their code does): they hand ``g_j = (1/m) sum_i [K_l(i, j) 2 (B_i - y_i)
      + alpha grad_{A_i} K_l(i, j)]`` to ``backward`` as the gradient of B_j and let Adam descend on
      it, so B_j moves along ``phi = -g``: ``phi(B_j)(l) = (1/m) sum_i [K_l(i, j) score_i(l) - alpha
      grad_{A_i} K_l(i, j)]`` (with beta = 1). The kernel term then ATTRACTS B_j towards the A_i.
    - ``form="repel"`` (SVGD's sign, hx's ``svgd=paired_repel``): ``phi(B_j)(l) = (1/m) sum_i
      [K_l(i, j) score_i(l) + alpha grad_{A_i} K_l(i, j)]``, which pushes B_j away from the A_i.

    The driving term is the same in both and pulls every model towards its targets. Model i's
    position l may be another input than model j's (each model has its own minibatch there, as in
    the authors' code).

    Args:
        fa: (m, n, d) detached predictions of draw A; fb: (m, n, d) detached predictions of draw B.
        y: (m, n, d) targets of each model's minibatch.
        repulsion: alpha. likelihood_scale: beta.
        form: ``"authors"`` or ``"repel"`` (:data:`PAIRED_FORMS`).
        bandwidth: ``"median"`` or ``"median_log"`` (the authors': median / log m).

    Returns:
        ``(phi: (m, n, d), info)``: B's ascent direction (the parameters move along +phi), with
        detached ``loss`` (B's mean squared error) and ``bandwidth``.
    """
    if form not in PAIRED_FORMS:
        raise ValueError(f"form must be one of {PAIRED_FORMS}, got {form!r}")
    m = fb.shape[0]
    score = (-2.0 * likelihood_scale) * (fb - y)  # (m, n, d)
    a, b, s = fa.transpose(0, 1), fb.transpose(0, 1), score.transpose(0, 1)  # (n, m, d)
    diff = b[:, None, :, :] - a[:, :, None, :]  # (n, i, j, d): B_j - A_i
    dist = diff.pow(2).sum(-1)  # (n, m, m)
    h = bandwidth_from_median(dist.flatten(1).median(dim=1).values, m, bandwidth)  # (n,)
    kernel = torch.exp(-dist / h[:, None, None])  # (n, i, j)
    drive = kernel.transpose(1, 2) @ s  # (n, j, d): sum_i K(i, j) score_i
    rep = (2.0 / h[:, None, None]) * (kernel[..., None] * diff).sum(1)  # (n, j, d): sum_i grad_{A_i} K(i, j)
    sign = -1.0 if form == "authors" else 1.0
    phi = ((drive + sign * repulsion * rep) / m).transpose(0, 1)  # (m, n, d)
    return phi, {"loss": (fb - y).pow(2).mean(), "bandwidth": h.mean()}
