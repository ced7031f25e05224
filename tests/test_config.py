"""The config tree composes for every option, and bad values fail at start-up with a clear message."""
from __future__ import annotations

import copy
import time
from pathlib import Path

import pytest
from omegaconf import DictConfig

from hx import config_dir
from hx.cli.validation import validate
from hx.core.config import ConfigError

METHODS = ["ours", "max", "disagreement", "random"]
SCALES = ["paper", "small", "smoke"]
MCTS_BUDGET = {"paper": (25, 10), "small": (15, 8), "smoke": (4, 3)}  # (iterations, rollouts)

# Composing is most of this module's CPU (about 0.2 s a config): several tests read the same
# composition (antmaze with method=max at each scale, the paper-sized presets of every env), so each
# distinct list of overrides is composed once per test process and every test gets a copy of its own.
_COMPOSED: dict[tuple[str, ...], DictConfig] = {}


@pytest.fixture
def composed(compose_cfg):
    """composed(overrides) -> compose_cfg(overrides), a deep copy of the one composition of those
    overrides (in that order) this module made."""

    def _composed(overrides=()) -> DictConfig:
        key = tuple(overrides)
        if key not in _COMPOSED:
            _COMPOSED[key] = compose_cfg(key)
        return copy.deepcopy(_COMPOSED[key])

    return _composed


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("scale", SCALES)
def test_every_method_and_scale_composes_and_validates(composed, method, scale):
    # env=chain (the default env, as test_defaults_are_the_quickstart_run checks) spelled out: the same
    # composition as the chain's row of the env x method x scale test below, composed once for both
    cfg = composed(["env=chain", f"method={method}", f"scale={scale}"])
    validate(cfg)
    if cfg.policy.name == "mcts":  # the scale's search budget reaches the planner, whatever the method
        assert (cfg.policy.iterations, cfg.policy.rollouts) == MCTS_BUDGET[scale]


CONTINUOUS_ENVS = ["acrobot", "antmaze", "antmaze_wide", "hand_block", "halfcheetah"]
ALL_METHODS = sorted(p.stem for p in (Path(config_dir()) / "method").glob("*.yaml"))


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("env", ["chain", *CONTINUOUS_ENVS])
def test_every_env_method_and_scale_composes_and_validates_or_says_why_not(composed, env, scale):
    for method in ALL_METHODS:
        cfg = composed([f"env={env}", f"method={method}", f"scale={scale}"])
        # SAC: continuous actions; icm: MCTS's imagined transitions have no observed next state
        if env == "chain" and method in ("rnd", "rnd_bonus", "sac", "psne", "disagreement_diff", "icm"):
            with pytest.raises(ConfigError, match="env=chain"):
                validate(cfg)
            continue
        if env == "halfcheetah" and method == "random":  # its default experiment is transfer
            with pytest.raises(ConfigError, match="experiment=explore"):
                validate(cfg)
            cfg = composed([f"env={env}", f"method={method}", f"scale={scale}", "experiment=explore"])
        validate(cfg)
        assert cfg.env.family == ("discrete" if env == "chain" else "continuous"), method  # the env picks it


@pytest.mark.parametrize("env", CONTINUOUS_ENVS)
def test_continuous_method_presets_and_paper_sizes(composed, env):
    picks = {m: composed([f"env={env}", f"method={m}", "scale=paper"]) for m in ALL_METHODS}  # the default scale
    assert picks["ours"].model.prior_points == "none"  # the domain prior is for finite input sets
    assert (picks["ours"].model.svgd, picks["ours"].model.likelihood) == ("amortized", "minibatch")
    expected = {"ours": ("generator", "variance", "sac_imagination"), "max": ("max_ensemble", "jrd", "sac_imagination"),
                "disagreement": ("ensemble", "variance", "sac_imagination"),
                "icm": ("ensemble", "icm", "sac_imagination"), "rnd": ("none", "rnd", "sac_reward"),
                "random": ("none", "none", "random"), "sac": ("none", "none", "none"), "psne": ("none", "none", "none"),
                "disagreement_diff": ("ensemble", "variance", "disagreement_diff")}
    for method, names in expected.items():
        cfg = picks[method]
        assert (cfg.model.name, cfg.reward.name, cfg.policy.name) == names, method
    # How the transfer's task agent learns: the baselines pick theirs, the others plain SAC.
    agents = {m: picks[m].task_agent.name for m in ALL_METHODS}
    assert (agents["sac"], agents["psne"], agents["rnd_bonus"], agents["ours"]) == ("sac", "psne", "rnd_bonus", "sac")
    for method in ("ours", "max", "disagreement", "icm"):
        m = picks[method].model
        assert (m.ensemble_size, list(m.hidden_sizes)) == (32, [512] * 4)
        assert m.activation == ("swish" if method == "max" else "relu")
        assert (m.lr, m.weight_decay, m.fit.batch_size, m.normalize, m.target) == (1e-4, 1e-5, 256, True, "delta")
        assert (m.fit.every, m.fit.epochs, m.fit.from_scratch) == (25, 50, True)  # [max]
        sac = picks[method].sac  # Table 1
        assert (sac.learning_rate, sac.batch_size, sac.alpha, list(sac.hidden_sizes)) == (1e-3, 4096, 0.02, [256, 256])
        assert (sac.gamma, sac.tau, sac.reward_scale) == (0.99, 5e-3, 1.0)
        p = picks[method].policy  # MAX's imagination schedule
        assert (p.n_actors, p.horizon, p.episodes, p.random_episodes, p.updates_per_episode, p.real_updates,
                p.fresh_agent) == (128, 50, 50, 3, 50, 100, True)
    g = picks["ours"].model
    assert (g.z_dim, list(g.generator_hidden)) == (32, [64, 64])
    assert (picks["ours"].experiment.steps, picks["ours"].experiment.warmup_steps) == (10000, 256)


def test_defaults_are_the_quickstart_run(composed):
    cfg = composed([])
    validate(cfg)
    assert (cfg.env.name, cfg.method.name, cfg.policy.name, cfg.experiment.name) == (
        "chain",
        "disagreement",
        "mcts",
        "explore",
    )
    assert (cfg.scale.name, cfg.model.ensemble_size, cfg.experiment.stop_when_complete) == ("paper", 5, True)
    assert cfg.tracking.uri is None  # -> sqlite:///<launch dir>/mlflow.db, or $MLFLOW_TRACKING_URI


def test_method_presets_pick_model_reward_policy_on_the_chain(composed):
    picks = {m: composed([f"method={m}"]) for m in METHODS}
    assert (picks["ours"].model.name, picks["ours"].reward.name, picks["ours"].policy.name) == (
        "generator",
        "variance",
        "mcts",
    )
    # The supplement runs MAX on the chain with a deterministic ensemble and JSD.
    assert (picks["max"].model.name, picks["max"].reward.name, picks["max"].policy.name) == ("ensemble", "jsd", "mcts")
    assert (picks["disagreement"].model.name, picks["disagreement"].reward.name) == ("ensemble", "variance")
    assert (picks["random"].model.name, picks["random"].policy.name) == ("none", "random")


def test_chain_paper_settings(composed):
    cfg = composed(["method=ours"])
    assert cfg.env.n_states == 40
    m = cfg.model
    assert (m.ensemble_size, list(m.hidden_sizes), m.activation) == (5, [256] * 4, "tanh")
    assert (m.lr, m.weight_decay, m.decoupled_weight_decay) == (1e-3, 1e-6, True)
    assert (m.fit.steps, m.fit.epochs, m.fit.every) == (10, None, 1)
    assert (cfg.policy.iterations, cfg.policy.rollouts) == (25, 10)
    assert cfg.experiment.episodes == 30
    # the function-space SVGD with the exact likelihood on the 80 inputs (docs/chain.md)
    assert (m.svgd, m.measurement, m.kernel, m.likelihood, m.repulsion) == (
        "functional",
        "domain",
        "pointwise",
        "domain",
        1.0,
    )
    assert m.prior_points == "none"
    validate(cfg)


def test_chain_supplement_is_the_literal_recipe(composed):
    cfg = composed(["env=chain_supplement", "method=ours"])
    validate(cfg)
    m = cfg.model
    assert (cfg.env.name, m.name, m.ensemble_size, list(m.hidden_sizes), m.activation) == (
        "chain",
        "generator",
        5,
        [256] * 4,
        "tanh",
    )
    assert (m.lr, m.weight_decay, m.fit.epochs, m.fit.steps) == (1e-4, 1e-6, 10, None)
    assert (cfg.policy.name, cfg.policy.leaf, cfg.policy.backup, cfg.policy.depth) == (
        "mcts_supplement",
        "rollouts",
        "mean",
        10,
    )
    assert (m.svgd, m.prior_points, m.repulsion) == ("amortized", "none", 1e-3)  # on the minibatch alone


def test_supplement_planner_stays_reachable_as_a_preset(composed):
    default, supplement = composed([]), composed(["policy=mcts_supplement"])
    validate(supplement)
    assert (supplement.policy.leaf, supplement.policy.backup, supplement.policy.depth) == ("rollouts", "mean", 10)
    assert (supplement.policy.iterations, supplement.policy.rollouts) == (25, 10)
    assert (default.policy.leaf, default.policy.backup, default.policy.depth) == ("values", "max", None)


def test_a_command_line_group_replaces_the_presets_pick_whole_under_the_env_and_scale(composed):
    """model=ensemble reward=jsd over method=ours: no key of the preset's generator or variance stays
    behind, the chain's model settings and the smoke sizes still apply on top, the other picks stay."""
    preset = composed(["env=chain", "method=ours", "scale=smoke"])
    cfg = composed(["env=chain", "method=ours", "model=ensemble", "reward=jsd", "scale=smoke"])
    validate(cfg)
    assert (cfg.model._target_, cfg.reward._target_) == ("hx.models.ensemble.Ensemble", "hx.rewards.jsd.JSD")
    assert not {"z_dim", "generator_hidden", "svgd", "repulsion"} & set(cfg.model)
    assert "space" not in cfg.reward
    m = cfg.model  # the chain's activation and target, smoke's sizes; the ensemble's default is relu, delta
    assert (m.activation, m.target, m.ensemble_size, list(m.hidden_sizes)) == ("tanh", "next_state", 3, [32, 32])
    assert (cfg.policy, cfg.sac, cfg.method) == (preset.policy, preset.sac, preset.method)


@pytest.mark.parametrize(
    "overrides, key, allowed",
    [
        (["model.ensemble_size=1"], "model.ensemble_size=1", "at least 2"),
        (["model.lr=-0.001"], "model.lr=-0.001", "> 0"),
        (["env.n_states=1"], "env.n_states=1", ">= 2"),
        (["experiment.episodes=0"], "experiment.episodes=0", "an integer >= 1"),
        (["policy.backup=median"], "policy.backup='median'", "mean or max"),
        (["model.activation=gelu"], "model.activation='gelu'", "tanh, relu, swish or leaky_relu"),
        (["model.fit.epochs=3"], "model.fit.epochs / model.fit.steps", "exactly one"),
        (["reward=jrd"], "reward='jrd'", "max_ensemble"),
        (["method=random", "policy=mcts"], "policy='mcts'", "learned models"),
        (["env=acrobot", "policy=mcts"], "policy='mcts'", "finite state set"),
        (["checkpoint.every=-5"], "checkpoint.every=-5", "an integer >= 0"),
        (["checkpoint.keep=0"], "checkpoint.keep=0", "an integer >= 1"),
        (["method=ours", "model.prior_points=all"], "model.prior_points='all'", "none or domain"),
        (
            ["env=acrobot", "method=ours", "model.prior_points=domain"],
            "model.prior_points='domain'",
            "finite set of inputs",
        ),
        (["method=ours", "model.prior_scale=0"], "model.prior_scale=0", "> 0"),
        (["env=acrobot", "method=max", "policy.agent.grad_clip=-1"], "policy.agent.grad_clip=-1",
         "null or a number > 0"),
        (
            ["env=acrobot", "method=max", "policy.real_transitions=some"],
            "policy.real_transitions='some'",
            "all or whole_rows",
        ),
        (["env=acrobot", "method=rnd", "policy.agent.normalize_states=true"], "policy.agent.normalize_states=True",
         "model=none has none"),
        (["env=acrobot", "method=disagreement_diff", "policy.normalize_states=1"], "policy.normalize_states=1",
         "true or false"),
    ],
)
def test_bad_values_name_key_value_and_what_is_allowed(composed, overrides, key, allowed):
    cfg = composed(overrides)
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    assert key in str(err.value)
    assert allowed in str(err.value)


def test_a_message_listing_options_reads_them_from_the_config_tree(composed):
    cfg = composed(["env=acrobot", "method=random", "reward=variance"])  # the variance reward without a model
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    listed = str(err.value).split("pick model=", 1)[1].split(" ", 1)[0].split("|")
    assert sorted(listed) == sorted(p.stem for p in (Path(config_dir()) / "model").glob("*.yaml") if p.stem != "none")
    assert "generator_authors" in listed  # an option added after the message was first written


def test_unknown_method_fails_before_compute_listing_the_options(hx_run):
    proc = hx_run("method=nope", check=False)
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    assert "nope" in text
    for method in METHODS:
        assert method in text


def test_out_of_range_value_stops_hx_run_before_any_run(hx_run, tmp_path):
    proc = hx_run("model.ensemble_size=1", "scale=smoke", check=False)
    assert proc.returncode == 2
    assert "model.ensemble_size=1" in proc.stderr
    assert not (tmp_path / "mlflow.db").exists()  # nothing was started


def test_help_lists_every_group_and_its_options(hx_run):
    proc = hx_run("--help", check=False)  # no store: the help opens none
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    conf = Path(config_dir())
    for group in ("env", "method", "model", "reward", "policy", "experiment", "paper", "scale", "sac"):
        options = sorted(p.stem for p in (conf / group).glob("*.yaml"))
        assert f"{group}: {', '.join(options)}" in out


class StoppedClock:
    """time.monotonic and time.sleep for the start-up check: the clock moves only when it sleeps, and
    each sleep is recorded (``then`` runs at the first one), so the waiting is seen, not timed. Other
    threads (a server's, pytest's) keep the real clock."""

    def __init__(self, monkeypatch, then=None) -> None:
        import threading

        self.now, self.slept, self.then = 0.0, [], then
        real_monotonic, real_sleep, main = time.monotonic, time.sleep, threading.main_thread()

        def here() -> bool:
            return threading.current_thread() is main

        monkeypatch.setattr(time, "monotonic", lambda: self.now if here() else real_monotonic())
        monkeypatch.setattr(time, "sleep", lambda s: self.sleep(s) if here() else real_sleep(s))

    def sleep(self, seconds: float) -> None:
        if not self.slept and self.then is not None:
            self.then()
        self.slept.append(seconds)
        self.now += seconds


def _free_port() -> int:
    import socket

    with socket.socket() as probe:  # a loopback port nobody listens on
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_an_unreachable_tracking_server_is_waited_for_then_refused(composed, monkeypatch):
    port = _free_port()
    cfg = composed([f"tracking.uri=http://127.0.0.1:{port}", "tracking.startup_wait_s=7", "scale=smoke"])
    clock = StoppedClock(monkeypatch)
    with pytest.raises(ConfigError, match=f"tracking.uri='http://127.0.0.1:{port}'.*no MLflow server.*after 7 s"):
        validate(cfg)
    assert clock.slept == [1.0, 2.0, 4.0]  # it asked again with growing pauses for all 7 s, then refused


def test_a_job_starting_while_its_server_restarts_waits_for_it(composed, monkeypatch):
    """A server that comes back within tracking.startup_wait_s: the start-up check passes."""
    import http.server
    import threading

    port, asked = _free_port(), []

    class Health(http.server.BaseHTTPRequestHandler):
        def do_GET(self):  # the http.server API
            asked.append(self.path)
            self.send_response(200)
            self.end_headers()
            self.wfile.write(b"OK")

        def log_message(self, *args):
            pass

    servers = []

    def come_back():  # the server is away at the first probe and answers once the check waits
        servers.append(http.server.HTTPServer(("127.0.0.1", port), Health))
        threading.Thread(target=servers[0].serve_forever, daemon=True).start()

    cfg = composed([f"tracking.uri=http://127.0.0.1:{port}", "tracking.startup_wait_s=20", "scale=smoke"])
    clock = StoppedClock(monkeypatch, then=come_back)
    try:
        validate(cfg)
    finally:
        if servers:
            servers[0].shutdown()
    assert clock.slept == [1.0]  # refused once, waited, then answered
    assert asked == ["/health"]


@pytest.mark.parametrize("scale", SCALES)
def test_max_on_antmaze_composes_maxs_procedure(composed, scale):
    """hx-run --cfg job env=antmaze method=max scale=paper: current-state starts, replay reset,
    deterministic acting, episode-start retraining, sampled Gaussian next states, JRD decay 0.1,
    MAX's maze - the same procedure at every scale."""
    cfg = composed(["env=antmaze", "method=max", f"scale={scale}"])
    validate(cfg)
    p = cfg.policy
    assert (p.start, p.reset_replay, p.deterministic, p.retrain_each_episode, p.next_state, p.resample) == (
        "current",
        True,
        True,
        True,
        "sample",
        "step",
    )
    assert (cfg.reward.name, cfg.reward.decay, cfg.reward.max_log_var) == ("jrd", 0.1, -1.0)
    e = cfg.env
    assert (e.cell_size, e.wall_height, e.obs_noise, e.reset_noise_scale, e.position_noise) == (
        2.0,
        6.0,
        0.02,
        0.1,
        0.0,
    )
    assert e.metric.cell_size == 2.0
    assert (p.agent.normalize_states, p.agent.policy_penalty, p.agent.grad_clip, p.real_transitions) == (
        True,
        1e-3,
        5.0,
        "all",
    )  # MAX's agent: normalized states, actor penalty, clipping, every transition
    if scale == "paper":
        assert (p.n_actors, p.horizon, p.episodes, p.random_episodes, p.real_updates, p.fresh_agent) == (
            128,
            50,
            50,
            3,
            100,
            True,
        )
    ours = composed(["env=antmaze", "method=ours", f"scale={scale}"])
    assert ours.reward.space == "next_state"  # the authors' variance, in env units
    wide = composed(["env=antmaze_wide", "method=max", f"scale={scale}"])
    assert (wide.env.cell_size, wide.env.wall_height, wide.env.obs_noise, wide.env.metric.cell_size) == (
        4.0,
        2.0,
        0.0,
        4.0,
    )


@pytest.mark.parametrize("method", ["max", "ours", "icm", "rnd"])
def test_sb3s_own_agent_is_one_override_away(composed, method):
    cfg = composed(["env=acrobot", f"method={method}", "policy/agent=sb3"])
    validate(cfg)
    a = cfg.policy.agent
    assert (a.normalize_states, a.policy_penalty, a.grad_clip) == (False, 0.0, None)


def test_maxs_own_ensemble_training_is_one_override_away(composed):
    m = composed(["env=antmaze", "method=max", "model=max_ensemble_code"]).model
    assert (m.lr, m.weight_decay, m.grad_clip, m.init, m.activation) == (1e-3, 0.0, 5.0, "max", "swish")
    m = composed(["env=antmaze", "method=max", "scale=paper"]).model  # the default scale, composed above
    assert (m.lr, m.weight_decay, m.grad_clip, m.init) == (1e-4, 1e-5, None, "torch")  # the supplement's
