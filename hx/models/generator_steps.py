"""The generator's training steps, one per SVGD variant (``model.svgd``; docs/methods.md section 1).

A mixin of :class:`hx.models.generator.Generator`: it reads the generator's settings (repulsion,
likelihood, prior, measurement points, kernel) and calls its ``generate``; the hypernetwork itself
lives in ``generator.py``.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import torch

from hx.models.layers import ensemble_forward
from hx.models.svgd import paired_direction, svgd_direction, svgd_from_score

if TYPE_CHECKING:
    from hx.models.normalizer import Standardizer


class SVGDSteps:
    """``train_step`` of the generator: amortized (with the domain prior when asked), paired
    (the authors' sign or SVGD's) or functional."""

    if TYPE_CHECKING:  # what the mixin reads of the Generator (hx.models.generator) and its DynamicsModel base
        svgd: str
        ensemble_size: int
        activation: str
        bandwidth: str
        kernel: str
        likelihood: str
        measurement: str
        prior_points: str
        repulsion: float
        likelihood_scale: float
        prior_repulsion: float
        prior_scale: float
        noise_std: float
        prior_std: float
        measurement_points: int
        box_margin: float
        domain: torch.Tensor | None
        input_norm: Standardizer
        _counts: tuple[int, torch.Tensor, torch.Tensor] | None

        @property
        def optimizer(self) -> torch.optim.Optimizer: ...

        def generate(self, m: int) -> list[tuple[torch.Tensor, torch.Tensor]]: ...

        def clip_gradients(self) -> None: ...

    def train_step(self, x: torch.Tensor, y: torch.Tensor, idx: torch.Tensor) -> dict[str, torch.Tensor]:
        """One SVGD step of m = ensemble_size fresh models on ONE shared minibatch: amortized (with
        ``prior_points="domain"``, also on the env's input domain towards the prior) or functional."""
        if self.svgd == "functional":
            return self._functional_step(x, y, idx)
        if self.svgd in ("paired", "paired_repel"):
            return self._paired_step(x, y, idx)
        xb, yb = x[idx[0]], y[idx[0]]  # (n, in), (n, d)
        m = self.ensemble_size
        layers = self.generate(m)
        f = ensemble_forward(xb.expand(m, *xb.shape), layers, self.activation)  # (m, n, d)
        with_prior = self.prior_points == "domain"  # then the repulsion acts on the domain points
        phi, info = svgd_direction(f.detach(), yb, 0.0 if with_prior else self.repulsion, self.likelihood_scale,
                                   self.bandwidth)
        outputs, directions = [f], [-phi]  # descend on -phi: parameters move along +phi
        if with_prior:
            xp = self._domain_inputs()  # (P, in)
            fp = ensemble_forward(xp.expand(m, *xp.shape), layers, self.activation)  # (m, P, d)
            zero = torch.zeros_like(fp[0])  # (P, d): the prior's mean
            phi_p, prior_info = svgd_direction(fp.detach(), zero, self.prior_repulsion, self.prior_scale,
                                               self.bandwidth)
            outputs.append(fp)
            directions.append(-phi_p)
            info["prior_bandwidth"] = prior_info["bandwidth"]
        self._step_along(outputs, directions)
        return info

    def _functional_step(self, x: torch.Tensor, y: torch.Tensor, idx: torch.Tensor) -> dict[str, torch.Tensor]:
        """Function-space SVGD on the minibatch plus the measurement points, with the posterior's
        score: ``-f / prior_std^2`` everywhere plus ``(N / n) (y - f) / noise_std^2`` on the batch
        (or, with ``likelihood="domain"``, ``c_l (y_l - f_l) / noise_std^2`` on each domain point)."""
        if self.likelihood == "domain":
            return self._domain_step(x, y)
        xb, yb = x[idx[0]], y[idx[0]]  # (n, in), (n, d) normalized
        big_n, n, m = x.shape[0], xb.shape[0], self.ensemble_size
        xm = self._measurement_points(x)  # (M, in) normalized
        xs = torch.cat([xb, xm], dim=0)  # (n + M, in)
        layers = self.generate(m)
        f = ensemble_forward(xs.expand(m, *xs.shape), layers, self.activation)  # (m, n + M, d)
        fd = f.detach()
        score = fd * (-1.0 / self.prior_std ** 2)  # (m, n + M, d) the prior's score
        resid = yb - fd[:, :n]  # (m, n, d)
        score[:, :n] += (big_n / n / self.noise_std ** 2) * resid  # the likelihood's, for all N points
        phi, info = svgd_from_score(fd, score, self.repulsion, self.kernel, self.bandwidth)
        info["loss"] = resid.pow(2).mean()
        self._step_along([f], [-phi])  # descend on -phi: parameters move along +phi
        return info

    def _paired_step(self, x: torch.Tensor, y: torch.Tensor, idx: torch.Tensor) -> dict[str, torch.Tensor]:
        """The authors' ``svgd_batch_values``: two independent draws A (detached, the kernel's
        reference) and B (trained) of m models, model i of both on its own minibatch i; per batch
        position l a kernel ``K_l(i, j)`` between ``A_i`` and ``B_j``, the score ``-2 beta (B_i - y_i)``
        of the elementwise squared error, and ``phi(B_j) = (1/m) sum_i [K_l(i, j) score_i -+
        alpha grad_{A_i} K_l(i, j)]``: minus for ``svgd="paired"`` (the authors' code, which descends
        on the SVGD sum: the kernel term attracts B_j to the other draw), plus for
        ``"paired_repel"`` (SVGD's sign: it repels). :func:`~hx.models.svgd.paired_direction`."""
        xb, yb = x[idx], y[idx]  # (m, n, in), (m, n, d): model i's own minibatch
        m = self.ensemble_size
        with torch.no_grad():
            fa = ensemble_forward(xb, self.generate(m), self.activation)  # (m, n, d)
        fb = ensemble_forward(xb, self.generate(m), self.activation)  # (m, n, d)
        b = fb.detach()
        form = "repel" if self.svgd == "paired_repel" else "authors"
        phi, info = paired_direction(fa, b, yb, self.repulsion, self.likelihood_scale, form=form,
                                     bandwidth=self.bandwidth)
        self._step_along([fb], [-phi])
        return info

    def _domain_step(self, x: torch.Tensor, y: torch.Tensor) -> dict[str, torch.Tensor]:
        """The functional step with the exact likelihood of all N transitions, summed per domain point."""
        counts, means = self._domain_counts(x, y)  # (P,), (P, d)
        xp = self._domain_inputs()  # (P, in)
        m = self.ensemble_size
        f = ensemble_forward(xp.expand(m, *xp.shape), self.generate(m), self.activation)  # (m, P, d)
        fd = f.detach()
        resid = means - fd  # (m, P, d); zero weight where a point has no data
        score = fd * (-1.0 / self.prior_std ** 2) + (counts[:, None] / self.noise_std ** 2) * resid
        phi, info = svgd_from_score(fd, score, self.repulsion, self.kernel, self.bandwidth)
        seen = counts > 0
        info["loss"] = resid[:, seen].pow(2).mean() if bool(seen.any()) else resid.new_zeros(())
        self._step_along([f], [-phi])
        return info

    def _domain_counts(self, x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """How many of the N normalized inputs ``x`` fall on each domain point, and the mean of
        their targets; computed once per data set (a refit's steps share it)."""
        if self._counts is not None and self._counts[0] == x.shape[0]:
            return self._counts[1], self._counts[2]
        xp = self._domain_inputs()  # (P, in)
        dist, where = torch.cdist(x, xp).min(dim=1)  # (N,)
        if bool((dist > 1e-4).any()):
            raise ValueError("model.likelihood='domain': an input of the data is not one of the env's domain "
                             f"points (off by {float(dist.max()):.3g}); use model.likelihood=minibatch")
        counts = torch.zeros(xp.shape[0], device=x.device).index_add_(0, where, torch.ones_like(dist))
        sums = torch.zeros(xp.shape[0], y.shape[1], device=x.device).index_add_(0, where, y)
        means = sums / counts.clamp_min(1.0)[:, None]
        self._counts = (x.shape[0], counts, means)
        return counts, means

    def _step_along(self, outputs: list[torch.Tensor], directions: list[torch.Tensor]) -> None:
        """One optimizer step of the generator with ``directions`` as the gradients of ``outputs``."""
        opt = self.optimizer
        opt.zero_grad(set_to_none=True)
        torch.autograd.backward(outputs, grad_tensors=directions)
        self.clip_gradients()
        opt.step()

    def _measurement_points(self, x: torch.Tensor) -> torch.Tensor:
        """The functional step's extra inputs (normalized): the env's domain, or a fresh uniform draw
        in the data's range widened by ``box_margin`` of its width on each side."""
        if self.measurement == "domain":
            return self._domain_inputs()
        low, high = x.min(0).values, x.max(0).values  # (in,)
        pad = self.box_margin * (high - low)
        u = torch.rand(self.measurement_points, x.shape[1], device=x.device)  # (M, in)
        return low - pad + u * (high - low + 2 * pad)

    def _domain_inputs(self) -> torch.Tensor:
        """(P, in) the env's whole input set, normalized as the data."""
        return self.input_norm.normalize(self._domain())

    def _domain(self) -> torch.Tensor:
        if self.domain is None:
            raise RuntimeError(
                "model.prior_points=domain needs the env's finite input set, which this experiment did "
                "not give (set_input_domain); only discrete envs such as the chain have one: use "
                "model.prior_points=none")
        return self.domain
