"""Dynamics models: shapes, bounds, training, minibatch streams, weight decay, SVGD."""
from __future__ import annotations

import functools
import math

import pytest
import torch
import torch.nn.functional as F

from hx.core.params import ConfigError
from hx.models import (
    Ensemble,
    FitSchedule,
    Generator,
    IndexSampler,
    MaxEnsemble,
    Prediction,
    Standardizer,
    ensemble_forward,
)
from hx.models.generator import DEFAULT_LIKELIHOOD_SCALE, DEFAULT_REPULSION
from hx.models.sampled_models import bounded_logvar
from hx.models.svgd import paired_direction, pairwise_sq_dists, svgd_direction, svgd_from_score

FAMILIES = [Ensemble, MaxEnsemble, Generator]


def make(cls, *, obs_dim=3, act_dim=2, ensemble_size=4, hidden_sizes=(16, 16), **kw):
    kw.setdefault("lr", 3e-3)
    kw.setdefault("weight_decay", 0.0)
    return cls(obs_dim=obs_dim, act_dim=act_dim, ensemble_size=ensemble_size,
               hidden_sizes=list(hidden_sizes), **kw)


def dynamics(n: int, g: torch.Generator, d: int = 2):
    """s' = s + 0.1 sin(s) + 0.5 a."""
    s = torch.randn(n, d, generator=g)
    a = torch.rand(n, d, generator=g) * 2 - 1
    return s, a, s + 0.1 * torch.sin(s) + 0.5 * a


# ---- shapes and bounds --------------------------------------------------------------------
@pytest.mark.parametrize("cls", FAMILIES)
@pytest.mark.parametrize("target", ["delta", "next_state"])
def test_predict_shapes_and_next_obs(cls, target):
    torch.manual_seed(0)
    model = make(cls, target=target, fit={"steps": 2})
    g = torch.Generator().manual_seed(0)
    obs, act, nxt = (t.repeat(1, 1) for t in (torch.randn(50, 3, generator=g),
                                              torch.randn(50, 2, generator=g),
                                              torch.randn(50, 3, generator=g)))
    model.fit(obs, act, nxt)
    pred = model.sample().predict(obs[:7], act[:7])
    assert isinstance(pred, Prediction)
    assert pred.mean.shape == (4, 7, 3) and pred.next_obs.shape == (4, 7, 3)
    if cls.probabilistic:
        assert pred.var.shape == (4, 7, 3) and bool((pred.var > 0).all())
    else:
        assert pred.var is None
    out = model.output_norm.denormalize(pred.mean)
    expected = obs[:7] + out if target == "delta" else out
    torch.testing.assert_close(pred.next_obs, expected)
    # per-model inputs (m, B, .) give the same as a shared batch when they are the same
    if cls is not Generator:  # a generator's sample() draws fresh models
        s = model.sample()
        per = s.predict(obs[:7].expand(4, 7, 3), act[:7].expand(4, 7, 2))
        torch.testing.assert_close(per.next_obs, s.predict(obs[:7], act[:7]).next_obs)


def test_sample_sizes():
    torch.manual_seed(0)
    ens = make(Ensemble)
    assert ens.sample().size == 4 and ens.sample(2).size == 2
    with pytest.raises(ValueError, match="m must be"):
        ens.sample(5)
    gen = make(Generator)
    assert gen.sample().size == 4 and gen.sample(9).size == 9
    obs, act = torch.randn(5, 3), torch.randn(5, 2)
    a, b = gen.sample(3).predict(obs, act).mean, gen.sample(3).predict(obs, act).mean
    assert not torch.allclose(a, b)  # fresh z at every call


def test_generator_weights_layout():
    torch.manual_seed(0)
    gen = make(Generator, hidden_sizes=(8,))
    layers = gen.generate(6)
    assert [(w.shape, b.shape) for w, b in layers] == [((6, 5, 8), (6, 1, 8)), ((6, 8, 3), (6, 1, 3))]
    # initial generated weights have roughly the spread of an nn.Linear init (std 1/sqrt(3 in))
    with torch.no_grad():
        w0 = gen.generate(256)[0][0]
    assert 0.5 < float(w0.std()) * math.sqrt(3 * 5) < 2.0


def test_max_logvar_bounded():
    torch.manual_seed(0)
    model = make(MaxEnsemble)
    with torch.no_grad():
        model.weights[-1].mul_(1e3)  # drive the raw outputs far into both tails
    pred = model.sample().predict(torch.randn(200, 3) * 10, torch.randn(200, 2) * 10)
    logvar = pred.var.log()
    assert float(logvar.min()) >= -5.0 - 1e-5 and float(logvar.max()) <= -1.0 + 1e-5
    assert float(logvar.min()) < -4.9 and float(logvar.max()) > -1.1  # both bounds reached
    raw = torch.tensor([-1e4, 0.0, 1e4])
    torch.testing.assert_close(bounded_logvar(raw), torch.tensor([-5.0, -3.0, -1.0]))


def test_max_ensemble_default_activation_and_override():
    assert make(MaxEnsemble).activation == "swish"
    assert make(MaxEnsemble, activation="tanh").activation == "tanh"


def test_ensemble_forward_matches_per_member_linear():
    torch.manual_seed(0)
    x = torch.randn(3, 5, 4)
    layers = [(torch.randn(3, 4, 6), torch.randn(3, 1, 6)), (torch.randn(3, 6, 2), torch.randn(3, 1, 2))]
    out = ensemble_forward(x, layers, "swish")
    for e in range(3):
        h = F.silu(x[e] @ layers[0][0][e] + layers[0][1][e])
        torch.testing.assert_close(out[e], h @ layers[1][0][e] + layers[1][1][e])


def test_standardizer_state():
    s = Standardizer(2)
    x = torch.tensor([[1.0, 5.0], [3.0, 5.0]])
    s.fit(x)
    torch.testing.assert_close(s.mean, torch.tensor([2.0, 5.0]))
    torch.testing.assert_close(s.std, torch.tensor([1.0, 1e-6]))  # constant dim clamped
    torch.testing.assert_close(s.denormalize(s.normalize(x)), x)
    assert {"mean", "std"} <= set(s.state_dict())
    model = make(Ensemble)
    assert "input_norm.mean" in model.state_dict() and "output_norm.std" in model.state_dict()


# ---- training ----------------------------------------------------------------------------
@pytest.mark.parametrize("cls", FAMILIES)
def test_fit_lowers_heldout_error(cls):
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    train, test = dynamics(500, g), dynamics(300, g)
    model = make(cls, obs_dim=2, act_dim=2, hidden_sizes=(32, 32), fit={"steps": 1})
    model.fit(*train)  # fits the normalizers: later errors are in the same space
    before = model.evaluate(*test)
    model.schedule = FitSchedule(steps=300, batch_size=64)
    stats = model.fit(*train)
    after = model.evaluate(*test)
    assert stats["steps"] == 300 and math.isfinite(stats["loss"])
    assert after < 0.2 * before and after < 0.1


def test_from_scratch_reinitializes():
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(1)
    data = dynamics(100, g)
    model = make(Ensemble, obs_dim=2, act_dim=2, fit={"steps": 1, "from_scratch": True})
    with torch.no_grad():
        model.weights[0].zero_()
    model.fit(*data)
    assert float(model.weights[0].detach().abs().mean()) > 0.1  # re-drawn, not one step away from 0


# ---- minibatch streams -------------------------------------------------------------------
def test_index_sampler_own_permutation_per_stream():
    torch.manual_seed(0)
    s = IndexSampler(streams=5, batch_size=3)
    s.set_size(10, restart=True)
    assert s.steps_per_pass() == 4
    batches = [s.next() for _ in range(4)]
    assert [b.shape for b in batches] == [(5, 3), (5, 3), (5, 3), (5, 1)]
    one_pass = torch.cat(batches, dim=1)  # (5, 10)
    assert bool((one_pass.sort(dim=1).values == torch.arange(10)).all())  # each a permutation
    assert len({tuple(r.tolist()) for r in one_pass}) == 5  # all different orders
    second = torch.cat([s.next() for _ in range(4)], dim=1)
    assert bool((second.sort(dim=1).values == torch.arange(10)).all())
    assert not torch.equal(second, one_pass)  # fresh permutations each pass


def test_index_sampler_bootstrap_has_replacement():
    torch.manual_seed(0)
    s = IndexSampler(streams=3, batch_size=50, bootstrap=True)
    s.set_size(50, restart=True)
    idx = s.next()  # (3, 50): one pass = each stream's own resample
    assert idx.shape == (3, 50)
    assert all(len(set(r.tolist())) < 50 for r in idx)


def _record_batches(model):
    seen = []
    nxt = model.index_sampler.next

    def record():
        idx = nxt()
        seen.append(idx.clone())
        return idx

    model.index_sampler.next = record
    return seen


def _recorded_ensemble(n: int, fit: dict):
    """n transitions, an ensemble with the schedule ``fit``, and the list its minibatches go to."""
    torch.manual_seed(0)
    data = dynamics(n, torch.Generator().manual_seed(1))
    model = make(Ensemble, obs_dim=2, act_dim=2, fit=fit)
    return data, model, _record_batches(model)


def test_members_see_own_permutations_continuing_across_fits():
    data, model, seen = _recorded_ensemble(12, {"steps": 2, "batch_size": 4})
    model.fit(*data)
    model.fit(*data)  # steps mode: the pass started in the first refit goes on
    one_pass = torch.cat(seen[:3], dim=1)  # (E, 12)
    assert bool((one_pass.sort(dim=1).values == torch.arange(12)).all())
    assert len({tuple(r.tolist()) for r in one_pass}) == model.ensemble_size


def test_epoch_mode_makes_whole_passes():
    data, model, seen = _recorded_ensemble(10, {"epochs": 2, "batch_size": 4})
    assert model.fit(*data)["steps"] == 6
    for p in (torch.cat(seen[:3], 1), torch.cat(seen[3:], 1)):
        assert bool((p.sort(dim=1).values == torch.arange(10)).all())
    gen = make(Generator, obs_dim=2, act_dim=2, fit={"epochs": 1, "batch_size": 4})
    gseen = _record_batches(gen)
    gen.fit(*data)
    assert all(b.shape[0] == 1 for b in gseen)  # one stream: all models share the minibatch


# ---- MAX's training options: gradient clipping and init ------------------------------------
@pytest.mark.parametrize("cls", FAMILIES)
def test_grad_clip_bounds_every_gradient_element(cls):
    g = torch.Generator().manual_seed(1)
    obs, act, nxt = dynamics(64, g, d=3)
    act = act[:, :2]
    largest = {}
    for clip in (None, 1e-4):
        torch.manual_seed(0)
        model = make(cls, fit={"steps": 1, "batch_size": 32}, grad_clip=clip)
        model.fit(obs, act, nxt)
        largest[clip] = max(float(p.grad.abs().max()) for p in model.parameters() if p.grad is not None)
    assert largest[None] > 1e-3  # unclipped gradients are larger than the bound...
    assert largest[1e-4] <= 1e-4 + 1e-12  # ...and clipped ones are not
    with pytest.raises(ValueError, match="grad_clip"):
        make(cls, grad_clip=0)


def test_max_init_has_zero_biases_and_xavier_scales():
    torch.manual_seed(0)
    model = make(MaxEnsemble, ensemble_size=8, hidden_sizes=(256, 256), init="max")
    layers = model.layers()
    assert all(float(b.detach().abs().max()) == 0.0 for _, b in layers)
    w0 = layers[0][0].detach()  # (E, 5, 256), swish: Xavier-uniform
    assert float(w0.abs().max()) <= math.sqrt(6 / (5 + 256)) + 1e-6
    w_out = layers[-1][0].detach()  # (E, 256, 6), linear output: Xavier-normal
    assert float(w_out.std()) == pytest.approx(math.sqrt(2 / (256 + 6)), rel=0.1)
    torch_init = make(MaxEnsemble, ensemble_size=8, hidden_sizes=(256, 256))
    assert float(torch_init.layers()[0][1].detach().abs().max()) > 0  # nn.Linear's init: uniform biases
    with pytest.raises(ValueError, match="init"):
        make(Ensemble, init="xavier")


# ---- weight decay (docs/methods.md section 1) ----------------------------------------------------
@pytest.mark.parametrize("decoupled", [False, True])
def test_weight_decay_on_weights_without_gradient(decoupled):
    """Coupled Adam L2 drives first-layer weights of never-seen one-hot inputs to ~0; AdamW not."""
    torch.manual_seed(0)
    n_states, seen_states = 32, 8
    s = torch.randint(0, seen_states, (200,))
    obs = F.one_hot(s, n_states).float()
    act = torch.randint(0, 2, (200, 1)).float()
    nxt = F.one_hot((s + 1) % n_states, n_states).float()
    model = Ensemble(obs_dim=n_states, act_dim=1, ensemble_size=3, hidden_sizes=[32],
                     activation="tanh", normalize=False, lr=1e-3, weight_decay=1e-6,
                     decoupled_weight_decay=decoupled, fit={"steps": 300, "batch_size": 32})
    assert isinstance(model.optimizer, torch.optim.AdamW if decoupled else torch.optim.Adam)
    unseen = lambda: float(model.weights[0].detach()[:, seen_states:n_states].abs().mean())  # noqa: E731
    before = unseen()
    model.fit(obs, act, nxt)
    if decoupled:
        assert unseen() == pytest.approx(before, rel=1e-3)
    else:
        assert unseen() < 0.05 * before


# ---- SVGD ----------------------------------------------------------------------------------
def test_pairwise_sq_dists_match_cdist():
    x = torch.randn(6, 20, dtype=torch.float64)
    torch.testing.assert_close(pairwise_sq_dists(x), torch.cdist(x, x).pow(2))


def test_svgd_direction_matches_autograd_and_repels():
    torch.manual_seed(0)
    m, n, d, alpha, beta = 5, 7, 2, 0.3, 2.0
    f = torch.randn(m, n, d, dtype=torch.float64)
    y = torch.randn(n, d, dtype=torch.float64)
    phi, info = svgd_direction(f, y, alpha, beta)
    # reference: autograd of sum_j K_ij log p_j-terms and of K, with h fixed
    h = info["bandwidth"]
    fj = f.clone().requires_grad_(True)
    logp = -beta * (fj - y).pow(2).mean(dim=(1, 2))  # (m,)
    (g_logp,) = torch.autograd.grad(logp.sum(), fj)
    fj2 = f.clone().requires_grad_(True)
    dist = (f.reshape(m, 1, -1) - fj2.reshape(1, m, -1)).pow(2).sum(-1) / n  # (i, j), grad to f_j
    kernel = torch.exp(-dist / h)
    rep = torch.stack([torch.autograd.grad(kernel[i].sum(), fj2, retain_graph=True)[0]
                       for i in range(m)])  # (i, m, n, d) -> summed over j below
    rep = rep.sum(1)
    ref = (torch.einsum("ij,jnd->ind", kernel.detach(), g_logp) + alpha * rep) / m
    torch.testing.assert_close(phi, ref)
    # two models either side of the data: the likelihood term pulls them together onto y, the
    # repulsive term (the difference made by alpha) pushes each away from the other
    f2 = torch.stack([y + 0.1, y - 0.1])  # (2, n, d)
    phi_rep, _ = svgd_direction(f2, y, 1.0, 1.0)
    phi_0, info_0 = svgd_direction(f2, y, 0.0, 1.0)
    assert "repulsion_ratio" not in info_0
    apart = f2[0] - f2[1]
    assert float((phi_0[0] * apart).sum()) < 0 and float((phi_0[1] * apart).sum()) > 0
    rep = phi_rep - phi_0
    assert float((rep[0] * apart).sum()) > 0 and float((rep[1] * apart).sum()) < 0


def _gap_toy(n, g):
    x = (torch.rand(n, 1, generator=g) + 1.0) * torch.where(torch.rand(n, 1, generator=g) < 0.5, -1.0, 1.0)
    return x, torch.empty(n, 0), torch.sin(x)  # x in [-2, -1] U [1, 2], no action


def _fit_gap_toy(repulsion: float):
    torch.manual_seed(0)
    g = torch.Generator().manual_seed(100)
    train, test = _gap_toy(200, g), _gap_toy(500, g)
    model = Generator(obs_dim=1, act_dim=0, ensemble_size=16, hidden_sizes=[64, 64],
                      target="next_state", lr=3e-3, weight_decay=0.0, repulsion=repulsion,
                      fit={"steps": 500, "batch_size": 64})
    model.fit(*train)
    gap, out = torch.linspace(-0.9, 0.9, 50)[:, None], torch.linspace(2.2, 3.0, 20)[:, None]
    with torch.no_grad():  # variance across 16 sampled models, averaged over 8 draws
        var = lambda x: sum(float(model.sample(16).predict(x, torch.empty(len(x), 0)).mean.var(0).mean())  # noqa: E731
                            for _ in range(8)) / 8
        return model.evaluate(*test), var(gap), var(out)


def test_svgd_repulsion_keeps_models_apart_off_data():
    """Default repulsion: clearly more spread in the gap and outside the data, fit still good."""
    assert DEFAULT_REPULSION > 0 and DEFAULT_LIKELIHOOD_SCALE > 0
    mse_rep, gap_rep, out_rep = _fit_gap_toy(DEFAULT_REPULSION)
    mse_0, gap_0, out_0 = _fit_gap_toy(0.0)
    assert gap_rep > 1.5 * gap_0, (gap_rep, gap_0)
    assert out_rep > 1.5 * out_0, (out_rep, out_0)
    assert mse_rep < 0.03 and mse_0 < 0.03, (mse_rep, mse_0)  # normalized targets: variance 1


def _fit_onehot_toy(prior_points: str):
    """A 12-state one-hot toy like the chain: data on states 0-5 only, 1000 steps; returns the models'
    variance (summed over outputs, mean over inputs) on the visited and on the unvisited inputs. (At
    1000 steps the ratios the test asks for, 10 and 3, were 26-43 and 11-25 over five seeds; at 1500,
    64-92 and 13-24.)"""
    torch.manual_seed(0)
    n_states, eye = 12, torch.eye(12)
    g = torch.Generator().manual_seed(3)
    s = torch.randint(0, 6, (200,), generator=g)
    a = torch.randint(0, 2, (200,), generator=g)
    obs, act, nxt = eye[s], torch.eye(2)[a], eye[(s + 2 * a - 1).clamp(0, n_states - 1)]
    model = Generator(obs_dim=n_states, act_dim=2, ensemble_size=5, hidden_sizes=[64, 64],
                      activation="tanh", target="next_state", normalize=False, lr=1e-3,
                      weight_decay=1e-6, repulsion=0.0, prior_points=prior_points,
                      fit={"steps": 1000, "batch_size": 32})
    all_s = torch.arange(n_states).repeat_interleave(2)
    all_obs, all_act = eye[all_s], torch.eye(2).repeat(n_states, 1)
    model.set_input_domain(all_obs, all_act)
    model.fit(obs, act, nxt)
    with torch.no_grad():
        var = model.sample(64).predict(all_obs, all_act).mean.var(0).sum(-1)  # (24,)
    return float(var[all_s < 6].mean()), float(var[all_s >= 6].mean())


def test_domain_prior_keeps_the_generator_apart_off_the_data():
    """prior_points=domain: the spread on unvisited inputs survives the fit, on visited ones it
    collapses; plain SVGD on the minibatch collapses both (docs/chain.md)."""
    visited, unvisited = _fit_onehot_toy("domain")
    _visited_0, unvisited_0 = _fit_onehot_toy("none")
    assert unvisited > 10 * visited, (visited, unvisited)
    assert unvisited > 3 * unvisited_0, (unvisited, unvisited_0)


@functools.cache
def _counts_toy_fit(**kw) -> torch.Tensor:
    """The fit of :func:`_counts_toy`, once per ``kw`` in this module: two tests read the same fit
    (svgd=functional, measurement=domain), which is seeded and so the same every time."""
    torch.manual_seed(0)
    eye, counts = torch.eye(12), (1, 6, 30)
    s_bulk = torch.randint(6, 10, (200,), generator=torch.Generator().manual_seed(3))
    s = torch.cat([torch.full((c,), k) for k, c in enumerate(counts)] + [s_bulk])
    obs, act, nxt = eye[s], torch.eye(2)[torch.ones_like(s)], eye[(s + 1).clamp(0, 11)]
    model = Generator(obs_dim=12, act_dim=2, ensemble_size=5, hidden_sizes=[64, 64], activation="tanh",
                      target="next_state", normalize=False, lr=1e-3, weight_decay=1e-6,
                      fit={"steps": 1500, "batch_size": 32}, **kw)
    all_s = torch.arange(12).repeat_interleave(2)
    all_obs, all_act = eye[all_s], torch.eye(2).repeat(12, 1)
    model.set_input_domain(all_obs, all_act)
    model.fit(obs, act, nxt)
    with torch.no_grad():
        return model.sample(64).predict(all_obs, all_act).mean


def _counts_toy(**kw) -> torch.Tensor:
    """12-state one-hot toy: s -> s+1 seen once (state 0), 6 times (state 1), 30 times (state 2),
    plus 200 transitions on states 6-9; a generator with ``kw`` fitted 1500 steps on it. Returns 64
    sampled models' predictions on every (state, action) input, (64, 24, 12), a copy of its own."""
    return _counts_toy_fit(**kw).clone()


COUNTS_TOY_VISITED = [1, 3, 5, 13, 15, 17, 19]  # action 1 at states 0-2 and 6-9


def _fit_counts_toy(**kw):
    """The counts toy: the models' mean prediction of the true next state at states 0-2, and their
    spread (summed over outputs) on the visited and unvisited inputs."""
    pred = _counts_toy(**kw)
    hits = [float(pred.mean(0)[2 * k + 1, k + 1]) for k in range(3)]
    visited = torch.zeros(24, dtype=torch.bool)
    visited[COUNTS_TOY_VISITED] = True
    spread = pred.var(0).sum(-1)
    return hits, float(spread[visited].mean()), float(spread[~visited].mean())


def test_functional_svgd_settles_on_deterministic_data_and_stays_apart_off_it():
    """svgd=functional: the likelihood counts every one of the N transitions (scaled by N / n), so
    a transition seen once is already predicted near its target (the amortized step with the domain
    prior, whose batch-mean likelihood acts as a pseudo-count, gives about 0.47 here, 0.79 after 6,
    0.96 after 30); the prior keeps the models apart on inputs without data."""
    hits, visited, unvisited = _fit_counts_toy(svgd="functional", repulsion=1.0, measurement="domain")
    assert hits[0] > 0.85 and hits[0] <= hits[2] + 0.05, hits
    assert unvisited > 3 * visited, (visited, unvisited)


def test_pointwise_kernel_keeps_far_more_spread_off_the_data_than_the_joint_one():
    """kernel=pointwise: one kernel per point moves d outputs, not (n + M) d, so five particles keep
    the prior's spread where there is no data (the joint kernel loses most of it) and still fit."""
    hits, visited, unvisited = _fit_counts_toy(svgd="functional", repulsion=1.0, measurement="domain",
                                               kernel="pointwise")
    _, _, unvisited_joint = _fit_counts_toy(svgd="functional", repulsion=1.0, measurement="domain")
    assert hits[0] > 0.85, hits
    assert unvisited > 20 * visited, (visited, unvisited)
    assert unvisited > 5 * unvisited_joint, (unvisited, unvisited_joint)


def test_pointwise_svgd_is_the_joint_one_on_a_single_point_and_repels_like_autograd():
    f, score = torch.randn(5, 1, 3), torch.randn(5, 1, 3)
    joint, _ = svgd_from_score(f, score, 0.7, "joint")
    point, _ = svgd_from_score(f, score, 0.7, "pointwise")
    assert torch.allclose(joint, point, atol=1e-6)
    f = torch.randn(4, 3, 2, requires_grad=True)  # the repulsive term is sum_j grad_{f_j} K_ij per point
    dist = (f[:, None] - f[None]).pow(2).sum(-1)  # (m, m, n)
    iu = torch.triu_indices(4, 4, offset=1)
    kernel = torch.exp(-dist / dist[iu[0], iu[1]].median(0).values.detach())
    expected = torch.stack([torch.autograd.grad(kernel[i].sum(), f, retain_graph=True)[0].sum(0)
                            - torch.autograd.grad(kernel[i].sum(), f, retain_graph=True)[0][i] for i in range(4)])
    phi, _ = svgd_from_score(f.detach(), torch.zeros(4, 3, 2), 1.0, "pointwise")
    assert torch.allclose(4 * phi, expected, atol=1e-5)


def _counts_toy_spread(**kw):
    """The counts toy with the functional step and a kernel per point: per count (1, 6, 30) the
    models' mean prediction of the true next state and their spread at that input, and the mean
    spread on unvisited inputs."""
    pred = _counts_toy(svgd="functional", repulsion=1.0, measurement="domain", kernel="pointwise", **kw)
    spread = pred.var(0).sum(-1)  # (24,)
    hits = [float(pred.mean(0)[2 * k + 1, k + 1]) for k in range(3)]
    unvisited = torch.ones(24, dtype=torch.bool)
    unvisited[COUNTS_TOY_VISITED] = False
    return hits, [float(spread[2 * k + 1]) for k in range(3)], float(spread[unvisited].mean())


def test_exact_domain_likelihood_concentrates_as_the_count_grows():
    """likelihood=domain: every transition counts at every step, so the posterior at an input
    tightens with its count (the prior's pull shrinks as 1 / count) and stays at the prior's
    spread where there is no data."""
    hits, spread, unvisited = _counts_toy_spread(likelihood="domain")
    assert min(hits) > 0.9, hits
    assert spread[2] < spread[1] < spread[0], spread
    assert unvisited > 20 * spread[0], (spread, unvisited)


def test_domain_likelihood_counts_every_transition_on_its_domain_point():
    model = make(Generator, svgd="functional", measurement="domain", likelihood="domain", normalize=False)
    obs, act = torch.eye(model.obs_dim)[[0, 0, 1]], torch.zeros(3, model.act_dim)
    model.set_input_domain(torch.eye(model.obs_dim), torch.zeros(model.obs_dim, model.act_dim))
    x, y = model._data(obs, act, torch.randn(3, model.obs_dim))
    counts, means = model._domain_counts(x, y)
    assert counts[:3].tolist() == [2.0, 1.0, 0.0]
    assert torch.allclose(means[0], (y[0] + y[1]) / 2) and torch.allclose(means[1], y[2])
    with pytest.raises(ValueError, match="not one of the env's domain points"):
        model._counts = None
        model._domain_counts(x + 0.5, y)
    with pytest.raises(ConfigError, match=r"model.likelihood='domain' is not allowed"):
        Generator.check_params({"svgd": "functional", "measurement": "box", "likelihood": "domain"})


def test_paired_repel_direction_is_the_svgd_sum_over_the_reference_draw():
    """svgd=paired_repel: phi(B_j)(l) = (1/m) sum_i [K_l(A_i, B_j) score_i(l) + alpha grad_{A_i} K_l(A_i, B_j)],
    written out with loops; the repulsive part points from the A_i towards B_j. (svgd=paired, the
    authors' sign: tests/test_generator_authors.py.)"""
    g = torch.Generator().manual_seed(0)
    fa, fb, y = (torch.randn(4, 3, 2, generator=g) for _ in range(3))
    phi, _ = paired_direction(fa, fb, y, 0.5, 1.0, form="repel")
    expected = torch.zeros_like(fb)
    for x in range(3):
        dist = torch.tensor([[float((fb[j, x] - fa[i, x]).pow(2).sum()) for j in range(4)] for i in range(4)])
        h = dist.flatten().median()
        for j in range(4):
            for i in range(4):
                k = torch.exp(-dist[i, j] / h)
                expected[j, x] += k * (-2.0) * (fb[i, x] - y[i, x]) + 0.5 * k * (2.0 / h) * (fb[j, x] - fa[i, x])
    assert torch.allclose(phi, expected / 4, atol=1e-5)
    only_repulsion, _ = paired_direction(fa, fb, fb, 1.0, 1.0, form="repel")  # zero residuals: the repulsion alone
    centre = fa.mean(0, keepdim=True)
    assert float(((fb - centre) * only_repulsion).sum()) > 0  # pushes B away from draw A


def test_paired_svgd_gives_each_model_its_own_minibatch():
    model = make(Generator, svgd="paired")
    assert model.num_streams() == model.index_sampler.streams == model.ensemble_size
    obs, act = torch.randn(40, model.obs_dim), torch.randn(40, model.act_dim)
    info = model.fit(obs, act, obs + 0.1 * act.sum(1, keepdim=True))
    assert math.isfinite(info["loss"]) and info["steps"] > 0


def test_functional_svgd_measures_in_a_box_around_the_data_on_continuous_inputs():
    model = make(Generator, svgd="functional", measurement_points=7, box_margin=0.5)
    x = torch.tensor([[0.0, -1.0], [2.0, 1.0]])
    points = model._measurement_points(x)
    assert points.shape == (7, 2)
    assert bool((points[:, 0] >= -1.0).all() and (points[:, 0] <= 3.0).all())  # range 2, widened by 1
    assert bool((points[:, 1] >= -2.0).all() and (points[:, 1] <= 2.0).all())
    obs, act = torch.randn(40, model.obs_dim), torch.randn(40, model.act_dim)
    info = model.fit(obs, act, obs + 0.1 * act.sum(1, keepdim=True))
    assert math.isfinite(info["loss"]) and info["steps"] > 0


def test_functional_svgd_needs_a_finite_domain_only_when_asked():
    with pytest.raises(ConfigError, match=r"model.measurement='domain' is not allowed"):
        Generator.check_env({"svgd": "functional", "measurement": "domain"}, family="continuous", env="acrobot")
    Generator.check_env({"svgd": "functional", "measurement": "box"}, family="continuous", env="acrobot")


def test_domain_prior_needs_the_domain():
    model = make(Generator, prior_points="domain")
    x = torch.zeros(8, model.obs_dim)
    with pytest.raises(RuntimeError, match="prior_points=domain needs the env's finite input set"):
        model.fit(x, torch.zeros(8, model.act_dim), x)


# ---- validation ----------------------------------------------------------------------------
@pytest.mark.parametrize("cls", FAMILIES)
@pytest.mark.parametrize("kw, name", [
    ({"ensemble_size": 0}, "ensemble_size"),
    ({"lr": -1.0}, "lr"),
    ({"weight_decay": -1e-3}, "weight_decay"),
    ({"activation": "gelu"}, "activation"),
    ({"target": "reward"}, "target"),
    ({"hidden_sizes": [16, 0]}, "hidden_sizes"),
    ({"fit": {"epochs": 2, "steps": 10}}, "epochs"),
    ({"fit": {"batch_size": 0}}, "batch_size"),
    ({"fit": {"every": 0}}, "every"),
    ({"fit": {"epoch": 3}}, "epoch"),
])
def test_validation_errors_name_the_argument(cls, kw, name):
    with pytest.raises(ValueError, match=name):
        make(cls, **kw)


def test_validation_messages():
    with pytest.raises(ValueError, match=r"model.ensemble_size=0 is not allowed: expected an integer >= 1"):
        make(Ensemble, ensemble_size=0)
    with pytest.raises(ValueError, match=r"model.lr=-1 is not allowed: expected a number > 0"):
        make(Ensemble, lr=-1)
    with pytest.raises(ValueError,
                       match=r"model.activation='gelu' is not allowed: expected tanh, relu, swish or leaky_relu"):
        make(Ensemble, activation="gelu")
    with pytest.raises(ValueError, match="repulsion"):
        make(Generator, repulsion=-1.0)
    with pytest.raises(ValueError, match="likelihood_scale"):
        make(Generator, likelihood_scale=0.0)
    with pytest.raises(ValueError, match=r"model.prior_points='all' is not allowed: expected none or domain"):
        make(Generator, prior_points="all")
    with pytest.raises(ValueError, match="prior_scale"):
        make(Generator, prior_scale=0.0)


def test_fit_schedule_from_mapping():
    s = FitSchedule.create({"every": 25, "epochs": 50, "from_scratch": True})
    assert (s.every, s.epochs, s.steps, s.from_scratch) == (25, 50, None, True)
    assert make(Ensemble, fit={"every": 25, "epochs": 50}).fit_every == 25
    assert FitSchedule.create(None) == FitSchedule()
