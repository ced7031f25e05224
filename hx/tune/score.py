"""A trial's objective: each job's final exploration metric, normalised per env, averaged.

A job returns its final exploration metric (``hx.experiments``: transitions explored on the chain,
coverage on the continuous envs), a fraction in [0, 1] whose scale differs between envs: random
actions cover most of the Acrobot grid and little of the Ant Maze. Left raw, the envs where every
learning rate covers a lot would weigh the least. ``hydra.sweeper.normalize``:

    gap     (value - reference) / (1 - reference): the share of what the reference left uncovered
            that the job covered; 0 = as good as the reference, 1 = everything. (hx's default)
    ratio   value / reference: how many times the reference's coverage (unbounded; envs where the
            reference covers little dominate the mean)
    none    the raw value

The reference is a job with ``hydra.sweeper.baseline``'s overrides (``method=random``) for the same
env and seed, run once per search and kept in it. The objective is the mean over the trial's jobs
(every env x seed), maximised.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

from hx.core.params import OneOf, fail

NORMALIZE = OneOf("gap", "ratio", "none")


def check_normalize(how: str, baseline: Sequence[str]) -> None:
    if not NORMALIZE.ok(how):
        fail("hydra.sweeper.normalize", how, NORMALIZE.expected)
    if how != "none" and not baseline:
        fail("hydra.sweeper.baseline", list(baseline),
             f"the overrides of the reference job (e.g. [method=random]) for normalize={how}")


def normalized(value: float, reference: float | None, how: str) -> float:
    """One job's score (see the module's docstring)."""
    if how == "none":
        return float(value)
    assert reference is not None
    if how == "ratio":
        if reference <= 0:
            raise ValueError(f"normalize=ratio: the reference job's value is {reference:g}; use normalize=gap")
        return float(value) / reference
    if reference >= 1.0:  # the reference covered everything: this env cannot tell learning rates apart
        return 0.0
    return (float(value) - reference) / (1.0 - reference)


def objective(values: Mapping[str, float], references: Mapping[str, float], how: str) -> tuple[float, dict[str, float]]:
    """(mean score, score per job label) of one trial's job values keyed by label."""
    scores = {label: normalized(v, references.get(label), how) for label, v in values.items()}
    return sum(scores.values()) / len(scores), scores
