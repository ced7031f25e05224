"""Minibatch indices: one random permutation stream per ensemble member (or one shared stream)."""
from __future__ import annotations

import torch


class IndexSampler:
    """S independent streams of minibatch indices into a data set of size N.

    Each stream walks through its own random permutation of the data (a new one per pass), so each
    member of a static ensemble sees the data in its own order [max][authors]. With ``bootstrap``,
    each stream instead walks through permutations of its own resample-with-replacement of the
    data, drawn anew at each :meth:`set_size` (a true bootstrap: a member's data set is fixed for a
    refit). All streams advance together, so every call returns a rectangular ``(S, b)`` tensor; the
    last batch of a pass is short (``b = N mod batch_size``) rather than straddling two passes.

    Args:
        streams: S, the number of independent streams (E for the static ensembles, 1 for SVGD,
            where all sampled models share the minibatch).
        batch_size: largest b.
        bootstrap: sample with replacement instead of permuting.
        device: where the index tensors live.
    """

    def __init__(self, streams: int, batch_size: int, bootstrap: bool = False,
                 device: torch.device | str | None = None):
        self.streams = streams
        self.batch_size = batch_size
        self.bootstrap = bootstrap
        self.device = device
        self.n = 0
        self._order: torch.Tensor | None = None  # (S, N') current pass
        self._pos = 0
        self._boot: torch.Tensor | None = None  # (S, N) bootstrap resample

    def set_size(self, n: int, restart: bool) -> None:
        """Point the sampler at a data set of ``n`` rows (the buffer grows between refits).

        Args:
            n: data set size.
            restart: start a fresh pass now (epoch mode); else finish the current pass first
                (its indices are all < the old n, so still valid) and use ``n`` from the next one.
        """
        if n < 1:
            raise ValueError(f"cannot sample minibatches from an empty data set (n={n})")
        self.n = n
        if self.bootstrap:
            self._boot = torch.randint(n, (self.streams, n), device=self.device)  # (S, N)
        if restart or self._order is None:
            self._new_pass()

    def _new_pass(self) -> None:
        order = torch.rand(self.streams, self.n, device=self.device).argsort(dim=1)  # (S, N)
        if self._boot is not None:
            order = self._boot.gather(1, order)  # (S, N) permuted bootstrap sample
        self._order, self._pos = order, 0

    def steps_per_pass(self) -> int:
        """Number of :meth:`next` calls that make one pass over ``n`` rows."""
        return -(-self.n // self.batch_size)

    def next(self) -> torch.Tensor:
        """(S, b) indices of the next minibatch of every stream."""
        assert self._order is not None, "call set_size first"
        if self._pos >= self._order.shape[1]:
            self._new_pass()
        idx = self._order[:, self._pos:self._pos + self.batch_size]  # (S, b)
        self._pos += idx.shape[1]
        return idx

    def get_state(self) -> dict:
        """Where every stream is (for a checkpoint)."""
        return {"n": self.n, "order": self._order, "pos": self._pos, "boot": self._boot}

    def set_state(self, state: dict) -> None:
        self.n, self._pos = int(state["n"]), int(state["pos"])
        move = lambda t: None if t is None else t.to(self.device)  # noqa: E731
        self._order, self._boot = move(state["order"]), move(state["boot"])
