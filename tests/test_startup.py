"""Start-up that costs nothing (issue 34): hx-run's help and refusals print before torch or MLflow's
store is imported, and a run that never compiles does not import torch._dynamo.

Each refusal or help page runs as ``python -m hx.cli`` (or hx-report's module) in a child forked off
tests/forked_cli.py's light server, which imported only light third-party libraries (it checks): the
child reports its exit status and which heavy modules were loaded by then, the server's own imports
included. The run and the optimizer questions, which need torch imported but torch._dynamo not, run in
children of its job server, which imports torch and Stable-Baselines3 but never torch._dynamo.
"""
from __future__ import annotations

import os
import textwrap
from pathlib import Path

import pytest
import torch
import yaml
from forked_cli import run_module
from store_template import seed_store

from hx import config_dir
from hx.core.adam import EagerAdam, EagerAdamW, unwrapped

HEAVY = ("torch", "torch._dynamo", "mlflow", "mlflow.store.tracking.sqlalchemy_store", "sqlalchemy", "matplotlib",
         "stable_baselines3")
STORE = {"mlflow", "mlflow.store.tracking.sqlalchemy_store", "sqlalchemy"}


def server_env() -> dict[str, str]:
    """The commands' environment: this one, with no MLflow store named by the environment."""
    return {**os.environ, "MLFLOW_TRACKING_URI": "", "PYTHONUNBUFFERED": "1"}


def probe(tmp_path: Path, *args: str, module: str = "hx.cli", preload: str = "light") -> tuple[int, list[str], str]:
    """(exit status, the heavy modules loaded when it exited, its stderr and stdout) of ``python -m module
    args`` run in ``tmp_path``, forked off tests/forked_cli.py's ``preload`` server."""
    proc = run_module(module, list(args), cwd=tmp_path, env=server_env(), preload=preload, report=HEAVY)
    assert proc.loaded is not None
    return proc.returncode, proc.loaded, proc.stderr + proc.stdout


def _store(tmp_path: Path) -> list[str]:
    return [f"tracking.uri=sqlite:///{tmp_path / 'mlflow.db'}", f"hydra.run.dir={tmp_path / 'run'}"]


@pytest.mark.parametrize("overrides, message", [
    (("method=ours", "seed=abc"), "seed='abc' is not allowed: expected an integer >= 0."),
    (("method=ours", "seed=-1"), "seed=-1 is not allowed"),
    (("device=gpu",), "device='gpu' is not allowed: expected auto, cpu, cuda or cuda:N."),
    (("checkpoint.keep=0",), "checkpoint.keep=0 is not allowed"),
    (("sed=3",), "did you mean seed=3?"),  # an unknown key: before Hydra composes
    (("method=ours_",), "did you mean method=ours?"),  # an unknown option
    (("env.n_states=1",), "env.n_states=1 is not allowed"),  # the env's own rules
    (("paper=chain",), "run the sweep with: hx-run -m"),       # a sweep preset without -m
    (("experiment=table1",), "run it with: hx-run -m paper=table1"),  # a preset's old name
])
def test_a_refusal_of_a_plain_value_prints_before_torch_is_imported(tmp_path, overrides, message):
    code, loaded, said = probe(tmp_path, "env=chain", "scale=smoke", *overrides, *_store(tmp_path))
    assert code == 2, said
    assert message in said and "Traceback" not in said, said
    assert loaded == [], f"{loaded} imported before the refusal:\n{said}"
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "run").exists()


def test_a_store_that_cannot_be_written_is_refused_without_torch_or_mlflow(tmp_path):
    code, loaded, said = probe(tmp_path, "env=chain", "scale=smoke", "tracking.uri=sqlite:////proc/hx/mlflow.db",
                               f"hydra.run.dir={tmp_path / 'run'}")
    assert code == 2 and "cannot write /proc/hx/mlflow.db" in said, said
    assert loaded == [], loaded


@pytest.mark.parametrize("overrides, message", [
    (("env=chain", "method=icm"),  # a reward / policy mismatch: both classes' contracts
     "method=icm cannot run on env=chain (it uses reward=icm): reward='icm' is not allowed: reward=icm needs the "
     "observed next observation, and policy=mcts scores only imagined transitions, which lack one; use a reward of "
     "the predictions alone (variance, jsd, jrd)."),
    (("env=chain", "method=ours", "model.ensemble_size=1"),  # a model parameter against the reward's needs
     "model.ensemble_size=1 is not allowed: reward=variance measures disagreement between members and needs at "
     "least 2."),
    (("env=acrobot", "method=ours", "model.prior_points=domain"),  # the model's own check of the env
     "model.prior_points='domain' is not allowed: domain needs an env with a finite set of inputs (the chain), and "
     "env=acrobot is continuous; use model.prior_points=none."),
    (("env=chain", "method=sac"),  # a task agent on a discrete env
     "method=sac cannot run on env=chain (it uses task_agent=sac): task_agent='sac' is not allowed: task_agent=sac "
     "is an SB3 SAC and SB3's SAC needs continuous (Box) actions; env=chain has discrete actions."),
    (("env=acrobot", "method=rnd_bonus", "reward=variance"),  # the reward a task agent needs
     "reward='variance' is not allowed: task_agent=rnd_bonus adds the bonus of hx.rewards.rnd.RND, and "
     "reward=variance is not one (method=rnd_bonus picks it)."),
    (("env=acrobot", "method=random", "experiment=transfer"),  # a transfer-experiment rule
     "method=random cannot run on env=acrobot (it uses policy=random): policy='random' is not allowed: "
     "experiment=transfer needs an exploration policy with weights to transfer, and policy=random has none; use "
     "experiment=explore for pure exploration, or method=sac for the baseline."),
    (("env=acrobot", "method=ours", "experiment=transfer", "transfer.total_steps=10"),
     "transfer.total_steps=10 is not allowed: expected more than the exploration (200) and warm-up (100) steps it "
     "counts: none would be left to train."),
    (("env=acrobot", "method=ours", "sac.batch_size=0"), "sac.batch_size=0 is not allowed: expected an integer >= 1."),
    (("env=chain", "method=ours", "policy.iterations=0"),  # a policy parameter
     "policy.iterations=0 is not allowed: expected an integer >= 1."),
    (("env=acrobot", "method=ours", "policy.agent.penalty_form=x"),  # the exploration agent's terms
     "policy.agent.penalty_form='x' is not allowed: expected max or pre_tanh."),
    (("env=acrobot", "method=disagreement_diff", "reward=icm"),  # a policy's own check of the pairing
     "reward='icm' is not allowed: policy=disagreement_diff ascends a reward of the predictions at (s, pi(s)); this "
     "one needs the observed next state (use reward=variance or jrd)."),
    (("env=acrobot", "method=ours", "reward=jsd"),  # a reward's env families
     "reward='jsd' is not allowed: reward=jsd reads each member's outputs as logits over the finite next states, "
     "but env=acrobot is a continuous env."),
    (("env=chain", "method=ours", "model.fit.batch_size=0"), "model.fit.batch_size=0 is not allowed: expected an "
                                                             "integer >= 1."),
    (("env=acrobot", "method=ours", "experiment.train_log_every=0"),
     "experiment.train_log_every=0 is not allowed: expected an integer >= 1."),
], ids=["reward-policy", "members", "model-env", "task-agent-env", "task-agent-reward", "transfer-policy",
        "transfer-budget", "sac", "policy-param", "agent-terms", "policy-pairing", "reward-family", "fit",
        "train-log"])
def test_a_refusal_the_classes_make_prints_before_torch_sb3_or_the_store(tmp_path, overrides, message):
    """Each option's class is asked through its contract (hx.core.contracts), so a refusal of the
    classes prints with neither torch, Stable-Baselines3, MLflow's store nor matplotlib loaded."""
    code, loaded, said = probe(tmp_path, "scale=smoke", *overrides, *_store(tmp_path))
    assert code == 2, said
    assert message in said and "Traceback" not in said, said
    assert loaded == [], f"{loaded} imported before the refusal:\n{said}"
    assert not (tmp_path / "mlflow.db").exists() and not (tmp_path / "run").exists()


ENVS = sorted(p.stem for p in (Path(config_dir()) / "env").glob("*.yaml"))


@pytest.mark.parametrize("env", ENVS)
def test_a_refusal_of_the_classes_on_every_env_prints_before_torch(tmp_path, env):
    """The env's own module is imported at start-up (its class checks its parameters): on no env does
    it bring torch, SB3 or the store with it."""
    from hx.envs import install_hint, is_installed

    code, loaded, said = probe(tmp_path, f"env={env}", "method=ours", "scale=smoke", "policy.seed=-1",
                               *_store(tmp_path))
    requires = (yaml.safe_load((Path(config_dir()) / "env" / f"{env}.yaml").read_text())["env"].get("requires")
                or [])
    missing = [package for package in requires if not is_installed(package)]
    expected = install_hint(env, missing[0]) if missing else "policy.seed=-1 is not allowed: expected an integer >= 0."
    assert code == 2 and expected in said and "Traceback" not in said, said
    assert loaded == [], f"{loaded} imported before the refusal:\n{said}"


def test_a_transfer_from_a_store_that_is_not_there_is_refused_without_mlflow(tmp_path):
    """The reused run's lookup (hx.run.store_checks) refuses a missing SQLite store itself: MLflow
    would create an empty store to look the run up in. Neither torch nor SB3 is imported for it."""
    code, loaded, said = probe(tmp_path, "env=acrobot", "method=ours", "experiment=transfer", "scale=smoke",
                               "experiment.explore_run_id=abc123", *_store(tmp_path))
    assert code == 2, said
    assert "experiment.explore_run_id='abc123' is not allowed" in said and "there is no store there" in said, said
    assert loaded == [], loaded  # the experiment's contract says what it reuses: its loop's module stays unimported
    assert not (tmp_path / "mlflow.db").exists()


@pytest.mark.parametrize("prog, module", [("hx-run", "hx.cli"), ("hx-report", "hx.analysis.report")])
def test_help_pages_import_neither_torch_nor_mlflow(tmp_path, prog, module):
    code, loaded, said = probe(tmp_path, "--help", module=module)
    assert code in (0, None), said
    assert prog in said and loaded == [], (loaded, said[:500])


def test_a_report_of_a_missing_store_is_refused_without_mlflow(tmp_path):
    code, loaded, said = probe(tmp_path, "chain", module="hx.analysis.report")
    assert code == 1 and "no MLflow store at" in said, said
    assert not ({"torch"} | STORE) & set(loaded), loaded  # matplotlib, which draws the report, may be
    assert not (tmp_path / "mlflow.db").exists()


def _forked(tmp_path: Path, name: str, code: str):
    """``code`` run as the module ``name`` in ``tmp_path``, in a child of tests/forked_cli.py's job server
    (which imported torch, SB3 and MLflow, never torch._dynamo): the finished process."""
    (tmp_path / f"{name}.py").write_text(code)  # found on the child's path as `python -m` finds it: in its cwd
    return run_module(name, [], cwd=tmp_path, env=server_env(), timeout=600)


# The chain's run is asked the same by tests/test_packaging.py, whose fresh chain job also checks that
# MuJoCo is never imported: one process for both questions.
@pytest.mark.slow
# 60 steps: the first refit at the 50th (warmup_steps) trains the SAC agent (hx's Adam), which then acts;
# with torch's Adam in EagerSAC this run imports torch._dynamo.
@pytest.mark.parametrize("run", [("env=acrobot", "method=ours", "experiment.steps=60")], ids=["acrobot"])
def test_a_run_that_never_compiles_does_not_import_dynamo(tmp_path, run):
    seed_store(tmp_path / "mlflow.db", cwd=tmp_path)
    code, loaded, said = probe(tmp_path, *run, "scale=smoke", *_store(tmp_path), preload="job")
    assert code in (0, None), said
    assert "[hx] done in" in said
    assert "torch" in loaded and "torch._dynamo" not in loaded, loaded


# ---- hx's Adam: torch's, without the torch._dynamo import ------------------------------------
def test_this_torch_s_wrappers_are_the_ones_looked_through():
    """Where a torch release wraps these methods in anything else, hx's Adam falls back to torch's
    methods and the run imports torch._dynamo again: this says so first."""
    for method in (torch.optim.Optimizer.add_param_group, torch.optim.Optimizer.zero_grad,
                   torch.optim.Optimizer.state_dict, torch.optim.Optimizer.load_state_dict, torch.optim.Adam.step):
        assert unwrapped(method) is not None, method

    def other_wrapper():
        pass

    assert unwrapped(other_wrapper) is other_wrapper  # a plain function is its own body
    other_wrapper.__wrapped__ = print  # a wrapper of a kind not looked through
    assert unwrapped(other_wrapper) is None


def _train(cls, fused: bool, weight_decay: float, steps: int = 4, resume_at: int = 2):
    """Parameters and optimizer state of a small net after ``steps`` steps of ``cls``, reloaded from
    its own state_dict into a new optimizer at step ``resume_at``."""
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(3, 5), torch.nn.Tanh(), torch.nn.Linear(5, 2))
    opt = cls(net.parameters(), lr=1e-2, weight_decay=weight_decay, fused=fused)
    x, y = torch.randn(16, 3), torch.randn(16, 2)
    for step in range(steps):
        if step == resume_at:
            saved = opt.state_dict()
            opt = cls(net.parameters(), lr=1e-2, weight_decay=weight_decay, fused=fused)
            opt.load_state_dict(saved)
        opt.zero_grad()
        torch.nn.functional.mse_loss(net(x), y).backward()
        opt.step()
    return [p.detach().clone() for p in net.parameters()], opt.state_dict()


@pytest.mark.parametrize("ours, theirs", [(EagerAdam, torch.optim.Adam), (EagerAdamW, torch.optim.AdamW)])
@pytest.mark.parametrize("fused", [False, True])
def test_hx_s_adam_computes_what_torch_s_computes(ours, theirs, fused):
    got, got_state = _train(ours, fused, weight_decay=0.1)
    want, want_state = _train(theirs, fused, weight_decay=0.1)
    for a, b in zip(got, want, strict=True):
        assert torch.equal(a, b)
    assert got_state["param_groups"] == want_state["param_groups"]
    for key, state in want_state["state"].items():
        for name, value in state.items():
            assert torch.equal(got_state["state"][key][name], value), name


FUSED_STEP_PROBE = """\
import sys
import torch
from hx.core.adam import EagerAdam, EagerAdamW
grouped = []
group = torch.optim.Optimizer._group_tensors_by_device_and_dtype
def counted(*args, **kwargs):
    grouped.append(1)
    return group(*args, **kwargs)
torch.optim.Optimizer._group_tensors_by_device_and_dtype = staticmethod(counted)
def train(cls):
    torch.manual_seed(0)
    used, unused = torch.nn.Linear(3, 2), torch.nn.Linear(3, 2)
    opt = cls([*used.parameters(), *unused.parameters()], lr=1e-2, weight_decay=0.1, fused=True)
    x = torch.randn(8, 3)
    counts = []
    for step in range(5):
        opt.zero_grad()
        loss = used(x).square().mean() + (unused(x).square().mean() if step < 3 else 0)
        loss.backward()
        grouped.clear()
        opt.step()
        counts.append(len(grouped))
    return [p.detach().clone() for p in (*used.parameters(), *unused.parameters())], counts
ours = {cls: train(cls) for cls in (EagerAdam, EagerAdamW)}
print("torch._dynamo" in sys.modules)  # torch's Adam, trained next, imports it
for cls, theirs in ((EagerAdam, torch.optim.Adam), (EagerAdamW, torch.optim.AdamW)):
    (got, got_counts), (want, want_counts) = ours[cls], train(theirs)
    print(cls.__name__, all(torch.equal(a, b) for a, b in zip(got, want, strict=True)), got_counts, want_counts)
"""


def test_hx_s_fused_step_after_the_first_skips_torch_s_grouping_and_falls_back_where_it_must(tmp_path):
    """From the second step on, a fused group's step is hx's two kernel calls (hx.core.adam._fused_step),
    not torch's grouping by device and dtype; a parameter without a gradient sends the step back to
    torch's, and either way the result is torch's, bit for bit. Forked: the path is taken while
    torch._dynamo is not loaded, which it is in the test process."""
    proc = _forked(tmp_path, "fused_step_probe", FUSED_STEP_PROBE)
    assert proc.returncode == 0, proc.stderr
    # hx: torch's first step, its own two, torch's once a gradient is missing; torch groups at every step
    assert proc.stdout.splitlines() == ["False"] + [f"{name} True [1, 0, 0, 1, 1] [1, 1, 1, 1, 1]"
                                                   for name in ("EagerAdam", "EagerAdamW")], proc.stdout


def test_hx_s_adam_and_sac_import_no_dynamo_and_the_step_hooks_run_once(tmp_path):
    """In one process, forked off tests/forked_cli.py's server (which never imports torch._dynamo):
    hx's SAC (hx.sb3.eager_sac) with a learned temperature is built, trained, saved and loaded, its
    optimizers are hx's Adam, and torch._dynamo stays unloaded; then building, stepping, saving and
    reloading hx's AdamW leaves it unloaded too; once torch._dynamo is loaded hx's Adam runs torch's own
    methods, and either way the step's hooks run once per step. (Two questions, one process: both need
    torch._dynamo never imported before they are asked.)"""
    code = textwrap.dedent("""\
        import sys
        import numpy as np
        import torch
        from gymnasium import spaces
        from hx.core.adam import EagerAdam
        from hx.core.utils import make_adam
        from hx.sb3.eager_sac import EagerSAC
        from hx.sb3.imagination_env import ImaginationVecEnv
        from hx.sb3.logger import sb3_logger
        env = ImaginationVecEnv(spaces.Box(-1, 1, (3,), np.float32), spaces.Box(-1, 1, (2,), np.float32),
                                n_actors=2, horizon=2)
        agent = EagerSAC("MlpPolicy", env, ent_coef="auto_0.5", learning_starts=0, batch_size=8,
                         policy_kwargs={"net_arch": [8]}, verbose=0)
        agent.set_logger(sb3_logger(None))
        agent.replay_buffer.add(np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 2)), np.zeros(2),
                                np.zeros(2), [{}, {}])
        agent.train(gradient_steps=2, batch_size=2)
        agent.save("agent.zip")
        loaded = EagerSAC.load("agent.zip")
        kinds = {type(o).__name__ for o in (agent.actor.optimizer, agent.critic.optimizer, agent.ent_coef_optimizer,
                                           loaded.actor.optimizer, loaded.ent_coef_optimizer)}
        trained = float(loaded.log_ent_coef) == float(agent.log_ent_coef) != float(np.log(0.5))
        print(sorted(kinds), trained, "torch._dynamo" in sys.modules)
        calls = []
        def steps(n):
            p = torch.nn.Parameter(torch.ones(3))
            opt = make_adam([p], 1e-2)
            opt.register_step_pre_hook(lambda *a: calls.append("pre"))
            opt.register_step_post_hook(lambda *a: calls.append("post"))
            for _ in range(n):
                opt.zero_grad(); (p ** 2).sum().backward(); opt.step()
            opt.load_state_dict(opt.state_dict())
            return p.detach().clone()
        before = steps(3)
        print("dynamo" if "torch._dynamo" in sys.modules else "no dynamo", len(calls))
        import torch._dynamo
        calls.clear()
        after = steps(3)
        print(len(calls), torch.equal(before, after))
    """)
    proc = _forked(tmp_path, "hx_adam_probe", code)
    assert proc.returncode == 0, proc.stderr
    sac, adam = proc.stdout.split("\n", 1)
    assert sac.split() == ["['EagerAdam']", "True", "False"], proc.stdout
    assert adam.split() == ["no", "dynamo", "6", "6", "True"], proc.stdout
