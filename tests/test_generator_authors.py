"""The authors' generator (neale/hypergan_rl) as options of model=generator, and their preset.

Each option changes what it names and nothing else by default; ``svgd=paired`` is pinned to the
authors' ``svgd_batch_values`` written out with loops (docs/generator_authors.md).
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from mlflow.tracking import MlflowClient
from store_template import seed_store

from hx.cli.validation import validate
from hx.core.config import ConfigError
from hx.models import Generator, ensemble_forward
from hx.models.svgd import paired_direction, svgd_direction

AUTHORS = dict(z_dim=32, generator_hidden=[16], z_sharing="shared", generator_activation="leaky_relu",
               generator_bias=False, generator_init="orthogonal", activation="leaky_relu", svgd="paired",
               bandwidth="median_log", repulsion=1e-3, lr=2e-4, weight_decay=1e-5,
               decoupled_weight_decay=False, grad_clip=4.0)


def make(**kw):
    kw.setdefault("ensemble_size", 4)
    kw.setdefault("hidden_sizes", [16, 16])
    return Generator(obs_dim=3, act_dim=2, **kw)


def data(n: int = 48, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    obs, act = torch.randn(n, 3, generator=g), torch.randn(n, 2, generator=g)
    return obs, act, obs + 0.1 * torch.sin(obs) + 0.3 * act.sum(1, keepdim=True)


# ---- the options, one at a time -------------------------------------------------------------
def test_shared_code_feeds_one_z_to_every_layer_generator():
    torch.manual_seed(0)
    z = make(z_sharing="shared").codes(5)  # (L, m, z)
    assert z.shape == (3, 5, 32)
    assert all(torch.equal(z[0], z[k]) for k in range(1, 3))
    assert not torch.equal(z[0, 0], z[0, 1])  # ...and each model its own
    z = make().codes(5)  # per_layer, the default
    assert not torch.equal(z[0], z[1])


def test_orthogonal_init_makes_every_generator_matrix_orthogonal():
    torch.manual_seed(0)
    gen = make(z_dim=16, generator_hidden=[16, 16], generator_init="orthogonal")
    eye = torch.eye(16)
    for w in gen.hidden_weights[0]:  # (z, 16) square, one per layer generator
        torch.testing.assert_close(w.T @ w, eye, atol=1e-5, rtol=0)
    for w, bw in zip(gen.head_weights, gen.bias_head_weights, strict=True):  # (16, in*out + out): orthonormal rows
        whole = torch.cat([w, bw], dim=1)
        torch.testing.assert_close(whole @ whole.T, eye, atol=1e-5, rtol=0)
    assert all(float(b.detach().abs().max()) == 0.0 for b in [*gen.head_biases, *gen.bias_head_biases])
    torch.manual_seed(0)
    plain = make(z_dim=16, generator_hidden=[16, 16])  # torch's init: not orthogonal
    w = plain.hidden_weights[0][0]
    assert not torch.allclose(w.T @ w, eye, atol=0.1)


def test_without_generator_bias_the_generator_has_no_bias_parameters():
    gen = make(generator_bias=False)
    assert len(gen.hidden_biases) == len(gen.head_biases) == len(gen.bias_head_biases) == 0
    with_bias = make()
    n_bias = sum(p.numel() for p in [*with_bias.hidden_biases, *with_bias.head_biases, *with_bias.bias_head_biases])
    n_params = lambda m: sum(p.numel() for p in m.parameters())  # noqa: E731
    assert n_params(with_bias) - n_params(gen) == n_bias > 0
    layers = gen.generate(3)  # the generated target layers keep their biases
    assert [tuple(b.shape) for _, b in layers] == [(3, 1, 16), (3, 1, 16), (3, 1, 3)]
    assert all(float(b.detach().abs().max()) > 0 for _, b in layers)
    info = gen.fit(*data())
    assert math.isfinite(info["loss"])


def test_generator_activation_is_leaky_where_asked():
    torch.manual_seed(0)
    z = torch.randn(3, 64, 32)
    assert float(make()._hidden(z).min()) >= 0.0  # relu, the default
    leaky = make(generator_activation="leaky_relu")._hidden(z)
    assert float(leaky.min()) < 0.0


def test_leaky_relu_target_nets_run_in_place_with_the_same_values_and_gradients():
    torch.manual_seed(0)
    x = torch.randn(2, 5, 3)
    w1, w2 = torch.randn(2, 3, 4, requires_grad=True), torch.randn(2, 4, 2, requires_grad=True)
    b1, b2 = torch.randn(2, 1, 4, requires_grad=True), torch.randn(2, 1, 2, requires_grad=True)
    out = ensemble_forward(x, [(w1, b1), (w2, b2)], "leaky_relu")
    ref = torch.baddbmm(b2, F.leaky_relu(torch.baddbmm(b1, x, w1), 0.01), w2)
    torch.testing.assert_close(out, ref)
    g = torch.autograd.grad(out.sum(), [w1, b1])
    g_ref = torch.autograd.grad(ref.sum(), [w1, b1])
    for a, b in zip(g, g_ref, strict=True):
        torch.testing.assert_close(a, b)
    gen = make(activation="leaky_relu")
    assert gen.sample(2).activation == "leaky_relu"


def test_median_log_bandwidth_divides_the_median_by_log_m():
    f = torch.tensor([0.0, 1.0, 3.0]).view(3, 1, 1)  # squared distances 1, 9, 4: median 4
    y = torch.zeros(1, 1)
    _, info = svgd_direction(f, y, 1e-3, 1.0)
    assert float(info["bandwidth"]) == pytest.approx(4.0)
    _, info = svgd_direction(f, y, 1e-3, 1.0, bandwidth="median_log")
    assert float(info["bandwidth"]) == pytest.approx(4.0 / math.log(3))
    # paired: per position the median of all m^2 pairs (A_i, B_j), here 0, 1, 1, 4, 4, 9, 9, 16, 25
    a, b = torch.tensor([0.0, 1.0, 3.0]).view(3, 1, 1), torch.tensor([0.0, 2.0, 5.0]).view(3, 1, 1)
    _, info = paired_direction(a, b, b, 1e-3, 1.0, bandwidth="median_log")
    assert float(info["bandwidth"]) == pytest.approx(4.0 / math.log(3))


def test_grad_clip_bounds_the_authors_generator_gradients_by_value():
    obs, act, nxt = data()
    largest = {}
    for clip in (None, 1e-5):
        torch.manual_seed(0)
        gen = make(**{**AUTHORS, "grad_clip": clip, "fit": {"steps": 1, "batch_size": 16}})
        gen.fit(obs, act, nxt)
        largest[clip] = max(float(p.grad.abs().max()) for p in gen.parameters() if p.grad is not None)
    assert largest[None] > 1e-4
    assert largest[1e-5] <= 1e-5 + 1e-12  # every element clipped (clip_grad_value_), not the norm


def test_defaults_are_the_supplements():
    gen = make()
    assert (gen.z_sharing, gen.generator_activation, gen.generator_bias, gen.generator_init, gen.bandwidth,
            gen.svgd, gen.grad_clip) == ("per_layer", "relu", True, "torch", "median", "amortized", None)


# ---- paired: the authors' sign, written out --------------------------------------------------
def authors_svgd_batch_values(fa, fb, y, alpha, log_bandwidth):
    """The authors' ``svgd_batch_values`` + ``batch_rbf_xy`` + their ``backward(grad_tensors=svgd)``
    and Adam's descent, with explicit loops over batch positions and particles: the direction the
    trained draw's predictions move in."""
    m, n, d = fb.shape
    move = torch.zeros_like(fb)
    for x in range(n):
        dist = [[float((fa[i, x] - fb[j, x]).pow(2).sum()) for j in range(m)] for i in range(m)]
        values = sorted((v for row in dist for v in row), reverse=True)
        h = values[m * m // 2]  # topk(k = m^2 // 2 + 1)'s last value
        if log_bandwidth:
            h = h / math.log(m)
        h = max(h, 1e-8)
        for j in range(m):
            svgd = torch.zeros(d)
            for i in range(m):
                kappa = math.exp(-dist[i][j] / h)
                logp_grad = 2.0 * (fb[i, x] - y[i, x])  # d/dB_i of mse_loss(reduction="none").sum()
                kappa_grad = -2.0 * (fa[i, x] - fb[j, x]) / h * kappa  # d kappa / d A_i
                svgd += kappa * logp_grad + alpha * kappa_grad
            move[j, x] = -svgd / m  # grad_tensors=svgd, then the optimizer descends
    return move


@pytest.mark.parametrize("bandwidth", ["median_log", "median"])
def test_paired_direction_is_the_authors_formula(bandwidth):
    g = torch.Generator().manual_seed(0)
    fa, fb, y = (torch.randn(4, 3, 2, generator=g, dtype=torch.float64) for _ in range(3))
    phi, _ = paired_direction(fa, fb, y, 0.5, 1.0, bandwidth=bandwidth)  # form="authors", svgd=paired
    expected = authors_svgd_batch_values(fa, fb, y, 0.5, bandwidth == "median_log")
    torch.testing.assert_close(phi, expected)
    repel, _ = paired_direction(fa, fb, y, 0.5, 1.0, form="repel", bandwidth=bandwidth)
    assert not torch.allclose(phi, repel)
    drive, _ = paired_direction(fa, fb, y, 0.0, 1.0, bandwidth=bandwidth)  # without the kernel term
    torch.testing.assert_close(phi - drive, -(repel - drive))  # the same term, the opposite sign


def test_the_authors_paired_step_attracts_and_paired_repel_repels():
    g = torch.Generator().manual_seed(1)
    fa, fb = (torch.randn(5, 4, 3, generator=g) for _ in range(2))
    centre = fa.mean(0, keepdim=True)
    attract, _ = paired_direction(fa, fb, fb, 1.0, 1.0)  # zero residuals: the kernel term alone
    repel, _ = paired_direction(fa, fb, fb, 1.0, 1.0, form="repel")
    assert float(((fb - centre) * attract).sum()) < 0 < float(((fb - centre) * repel).sum())


@pytest.mark.parametrize("svgd", ["paired", "paired_repel"])
def test_the_generator_step_moves_draw_b_along_the_paired_direction(svgd, monkeypatch):
    """train_step hands -phi to backward (descent then moves along +phi), phi of the asked form."""
    torch.manual_seed(0)
    gen = make(svgd=svgd, bandwidth="median_log")
    seen = {}

    def record(outputs, directions):
        seen["directions"] = directions

    monkeypatch.setattr(gen, "_step_along", record)
    obs, act, nxt = data()
    x, y = gen._data(obs, act, nxt)
    idx = torch.randint(0, len(x), (gen.ensemble_size, 8))
    torch.manual_seed(3)
    gen.train_step(x, y, idx)
    torch.manual_seed(3)
    with torch.no_grad():
        fa = ensemble_forward(x[idx], gen.generate(4), gen.activation)
        fb = ensemble_forward(x[idx], gen.generate(4), gen.activation)
    form = "repel" if svgd == "paired_repel" else "authors"
    phi, _ = paired_direction(fa, fb, y[idx], gen.repulsion, gen.likelihood_scale, form=form, bandwidth="median_log")
    torch.testing.assert_close(seen["directions"][0], -phi)


# ---- validation ------------------------------------------------------------------------------
@pytest.mark.parametrize("key, value, expected", [
    ("z_sharing", "both", "per_layer or shared"),
    ("generator_activation", "tanh", "relu or leaky_relu"),
    ("generator_bias", "no", "true or false"),
    ("generator_init", "xavier", "torch or orthogonal"),
    ("bandwidth", "mean", "median or median_log"),
    ("svgd", "paired_attract", "amortized, functional, paired or paired_repel"),
])
def test_a_bad_value_names_the_key_the_value_and_what_is_expected(compose_cfg, key, value, expected):
    with pytest.raises(ConfigError, match=f"model.{key}={value!r} is not allowed: expected {expected}"):
        make(**{key: value})
    cfg = compose_cfg(["env=acrobot", "method=ours", "model=generator_authors", f"model.{key}={value}"])
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    assert f"model.{key}={value!r}" in str(err.value) and expected in str(err.value)


# ---- the preset ------------------------------------------------------------------------------
def test_the_preset_composes_the_authors_choices_over_method_ours(compose_cfg):
    cfg = compose_cfg(["env=acrobot", "method=ours", "model=generator_authors", "scale=paper"])
    validate(cfg)
    m = cfg.model
    assert (cfg.method.name, m.name, m._target_) == ("ours", "generator", "hx.models.generator.Generator")
    assert {k: m[k] for k in AUTHORS} == {**AUTHORS, "generator_hidden": [16]}
    assert (m.ensemble_size, list(m.hidden_sizes)) == (32, [512, 512, 512, 512])  # the scale's sizes stay
    assert cfg.reward.name == "variance"


@pytest.mark.parametrize("scale", ["paper", "small", "smoke"])
@pytest.mark.parametrize("env", ["chain", "acrobot", "antmaze", "antmaze_wide", "hand_block", "halfcheetah"])
def test_the_preset_composes_and_validates_on_every_env_and_scale(compose_cfg, env, scale):
    cfg = compose_cfg([f"env={env}", "method=ours", "model=generator_authors", f"scale={scale}"])
    validate(cfg)
    assert (cfg.model.svgd, cfg.model.z_sharing) == ("paired", "shared")  # over the env's own SVGD choice


def test_the_preset_explores_acrobot_at_smoke_scale(compose_cfg, tmp_path, monkeypatch):
    from hx.run.job import Job
    from hx.run.lifecycle import run_tracked

    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    cfg = compose_cfg(["env=acrobot", "method=ours", "model=generator_authors", "scale=smoke",
                       f"tracking.uri={uri}"])
    validate(cfg)
    run_tracked(cfg, Job.current())
    client = MlflowClient(uri)
    (run,) = client.search_runs([client.get_experiment_by_name("hx").experiment_id])
    assert run.info.status == "FINISHED"
    assert np.isfinite(run.data.metrics["model_loss"])
    assert run.data.metrics["angle_bins_visited"] >= 1
