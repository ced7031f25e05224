"""Intrinsic rewards (hx.rewards): zero on agreement, monotone in spread, JRD vs Monte Carlo."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import torch

from hx.models.prediction import Prediction
from hx.rewards import JRD, JSD, Variance

E, B, D = 5, 4, 3


def spread_prediction(scale: float, seed: int = 0, var: float | None = 0.3) -> Prediction:
    """E members around a common centre, spread by ``scale`` (the same directions for every scale)."""
    g = torch.Generator().manual_seed(seed)
    centre = torch.randn(1, B, D, generator=g, dtype=torch.float64)
    offsets = torch.randn(E, B, D, generator=g, dtype=torch.float64)
    mean = centre + scale * offsets  # (E, B, D)
    variance = None if var is None else torch.full((E, B, D), var, dtype=torch.float64)
    return Prediction(mean=mean, var=variance, next_obs=mean.clone())


@pytest.mark.parametrize("reward", [Variance(), JSD(), JSD(temperature=0.5), JRD()])
def test_zero_on_agreement_and_monotone_in_spread(reward):
    values = [reward(spread_prediction(scale)) for scale in (0.0, 0.1, 0.5, 1.0, 2.0)]
    for v in values:
        assert v.shape == (B,)
    assert values[0].abs().max() < 1e-6
    for smaller, larger in itertools.pairwise(values):
        assert (larger > smaller).all()


def test_variance_is_population_variance_summed_over_dims():
    pred = spread_prediction(1.0)
    expected = ((pred.mean - pred.mean.mean(0)) ** 2).mean(0).sum(-1)
    torch.testing.assert_close(Variance()(pred), expected)


def test_jsd_matches_definition():
    pred = spread_prediction(1.0)
    p = torch.softmax(pred.mean, dim=-1)  # (E, B, D)
    entropy = lambda q: -(q * q.log()).sum(-1)  # noqa: E731
    expected = entropy(p.mean(0)) - entropy(p).mean(0)
    torch.testing.assert_close(JSD()(pred), expected)


def test_jrd_zero_with_unequal_but_shared_variances():
    """All members the same Gaussian (per-dim variances differ across dims): divergence 0."""
    mean = torch.randn(1, B, D, dtype=torch.float64).expand(E, B, D)
    var = torch.rand(1, B, D, dtype=torch.float64).add(0.1).expand(E, B, D)
    out = JRD()(Prediction(mean=mean, var=var, next_obs=mean))
    assert out.abs().max() < 1e-6


def test_jrd_is_not_clamped_variance_only_disagreement_can_be_negative():
    """Renyi-2 entropy is not concave: members with equal means and unequal variances can give a
    (small) negative JRD. The reward reports the exact value (as MAX does), unclamped."""
    mean = torch.zeros(E, B, D, dtype=torch.float64)
    log_v = 0.5 * torch.linspace(-1.0, 1.0, E, dtype=torch.float64).view(E, 1, 1).expand(E, B, D)
    out = JRD(decay=1.0)(Prediction(mean=mean, var=log_v.exp(), next_obs=mean))
    assert (out < 0).all() and (out > -0.1).all()
    # spreading the means on top of it makes it positive and growing
    pred = spread_prediction(1.0)
    pred.var = log_v.exp()
    wider = spread_prediction(2.0)
    wider.var = log_v.exp()
    assert (JRD()(wider) > JRD()(pred)).all() and (JRD()(pred) > 0).all()


def test_jrd_matches_monte_carlo():
    """H2(mix) = -log E_{x ~ mix}[p_mix(x)], estimated by sampling the mixture."""
    torch.manual_seed(0)
    e, b, d, n = 4, 3, 2, 200_000
    mean = torch.randn(e, b, d, dtype=torch.float64)
    var = torch.rand(e, b, d, dtype=torch.float64) * 0.5 + 0.1
    exact = JRD(decay=1.0)(Prediction(mean=mean, var=var, next_obs=mean))  # (b,): no rescaling

    comp = torch.randint(e, (n, b))  # (n, b) which member each sample comes from
    idx = comp.unsqueeze(-1).expand(n, b, d)
    mu_s = torch.gather(mean.expand(n, e, b, d), 1, idx.unsqueeze(1)).squeeze(1)  # (n, b, d)
    var_s = torch.gather(var.expand(n, e, b, d), 1, idx.unsqueeze(1)).squeeze(1)
    x = mu_s + var_s.sqrt() * torch.randn(n, b, d, dtype=torch.float64)  # (n, b, d)
    log_comp = -0.5 * (  # (n, e, b) log N(x; mu_i, V_i)
        (x.unsqueeze(1) - mean).square() / var + torch.log(2 * math.pi * var)
    ).sum(-1)
    p_mix = (torch.logsumexp(log_comp, dim=1) - math.log(e)).exp()  # (n, b)
    h2_mix = -p_mix.mean(0).log()  # (b,)
    h2_parts = (0.5 * var.log().sum(-1) + 0.5 * d * math.log(4 * math.pi)).mean(0)  # (b,)
    mc = h2_mix - h2_parts
    assert (exact > 0.05).all()
    torch.testing.assert_close(exact, mc, rtol=0.03, atol=0.0)


def maxs_jrd(mu, var, decay=0.1, max_log_var=-1.0):
    """MAX's JensenRenyiDivergenceUtilityMeasure, restated with numpy on (n_actors, E, d) inputs
    already in the renormalized delta space: rescale the variances, then the closed form with
    MAX's constants (entropy of the mixture without the (2 pi)^(d/2) factor, of the parts with
    d log(2) / 2)."""
    top = np.exp(max_log_var)
    var = top - decay * (top - var)
    diff = mu[:, :, None] - mu[:, None, :]  # (n, E, E, d)
    var_sum = var[:, :, None] + var[:, None, :]
    log_z = -0.5 * ((diff ** 2 / var_sum).sum(-1) + np.log(var_sum).sum(-1))  # (n, E, E)
    log_z = log_z.reshape(len(mu), -1)
    top_z = log_z.max(1, keepdims=True)
    h_mix = (-top_z - np.log(np.exp(log_z - top_z).mean(1, keepdims=True)))[:, 0]
    h_parts = np.log(var).sum(-1).mean(1) / 2 + mu.shape[-1] * np.log(2) / 2
    return h_mix - h_parts


def test_rescaled_jrd_equals_maxs_formula_on_given_numbers():
    rng = np.random.default_rng(3)
    n, e, d = 6, 5, 4
    mu = rng.normal(size=(n, e, d))
    var = np.exp(rng.uniform(-5.0, -1.0, size=(n, e, d)))  # inside the ensemble's bounds
    pred = Prediction(mean=torch.as_tensor(mu).transpose(0, 1), var=torch.as_tensor(var).transpose(0, 1),
                      next_obs=torch.as_tensor(mu).transpose(0, 1))
    for decay in (0.1, 0.5, 1.0):
        ours = JRD(decay=decay)(pred).numpy()
        np.testing.assert_allclose(ours, maxs_jrd(mu, var, decay=decay), rtol=1e-10, atol=1e-10)
    # the rescaling changes what is rewarded: on unequal variances the two orders differ
    assert not np.array_equal(np.argsort(JRD(decay=0.1)(pred).numpy()), np.argsort(JRD(decay=1.0)(pred).numpy()))
    with pytest.raises(ValueError, match=r"reward.decay"):
        JRD(decay=0.0)


def test_variance_in_next_state_units_or_the_models_output_space():
    pred = spread_prediction(1.0)
    pred.next_obs = 3.0 * pred.mean + 1.0  # env units: the normalized output times its scale, plus s
    torch.testing.assert_close(Variance()(pred), 9.0 * Variance(space="output")(pred))
    with pytest.raises(ValueError, match=r"reward.space"):
        Variance(space="delta")


def test_jrd_requires_variance():
    with pytest.raises(ValueError, match="var"):
        JRD()(spread_prediction(1.0, var=None))


def test_too_few_members_and_declared_needs():
    one = Prediction(mean=torch.zeros(1, B, D), var=torch.ones(1, B, D), next_obs=torch.zeros(1, B, D))
    for reward in (Variance(), JSD(), JRD()):
        assert reward.min_members == 2 and not reward.needs_next_obs
        with pytest.raises(ValueError, match="members"):
            reward(one)
    assert JRD.needs_variance and not Variance.needs_variance and not JSD.needs_variance
    with pytest.raises(ValueError, match="temperature"):
        JSD(temperature=0.0)


def test_gradients_flow_and_float32():
    mean = torch.randn(E, B, D, requires_grad=True)
    pred = Prediction(mean=mean, var=torch.ones(E, B, D), next_obs=mean)
    for reward in (Variance(), JSD(), JRD()):
        out = reward(pred)
        assert out.dtype == torch.float32 and out.shape == (B,)
        (grad,) = torch.autograd.grad(out.sum(), mean)
        assert torch.isfinite(grad).all() and grad.abs().sum() > 0
