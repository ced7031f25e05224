"""Adding an option touches its own files only: a new policy, reward and model, each a class and a
config file written by this test outside the repository, run end to end through hx-run with no
file under hx/ changed; their declared parameter rules are checked at start-up like hx's own.

The module lies in the directory hx-run is started from, which Python searches first, as a user's
module on PYTHONPATH would be found: hx imports a `_target_` the same way wherever it is found, and
an unchanged environment lets the jobs fork off the tests' server (tests/forked_cli.py) instead of
paying a fresh interpreter's imports four times."""
from __future__ import annotations

import textwrap

import pytest
from mlflow.tracking import MlflowClient

PLUGIN = '''
"""Options of a user's own, outside hx."""
import numpy as np
import torch

from hx.models.ensemble import Ensemble
from hx.core.params import Int, Num
from hx.policies.base import ExplorationPolicy
from hx.rewards.base import IntrinsicReward


class SwingPolicy(ExplorationPolicy):
    """Pushes along the sign of the first observed value, ``gain`` times the action bound."""

    needs_model = True
    needs_reason = "counts the model's refits"
    PARAMS = {"gain": Num(low=0, high=1), "seed": Int(0)}

    def __init__(self, *, action_space, model, gain=0.5, seed=0):
        self.check_params({"gain": gain, "seed": seed})
        self.action_space, self.model, self.gain = action_space, model, float(gain)
        self.refits = 0

    def act(self, obs):
        return (self.gain * np.sign(obs[0] + 1e-9) * self.action_space.high).astype(np.float32)

    def update(self, buffer, state):
        self.refits += 1
        return {"swing_refits": float(self.refits)}

    def get_state(self):
        return {"refits": self.refits}

    def set_state(self, state):
        self.refits = int(state["refits"])


class SpreadReward(IntrinsicReward):
    """The members' spread of predicted next states, raised to ``power``."""

    min_members = 2
    PARAMS = {"power": Num(low=0)}

    def __init__(self, power=1.0):
        self.check_params({"power": power})
        self.power = float(power)

    def __call__(self, pred, next_obs=None):
        self.check(pred, next_obs)
        return pred.next_obs.std(dim=0).sum(dim=-1).pow(self.power)


class HuberEnsemble(Ensemble):
    """A static ensemble trained on the Huber loss with threshold ``delta``."""

    PARAMS = {"delta": Num(low=0)}

    def __init__(self, *, delta=1.0, **kwargs):
        self.check_params({"delta": delta})
        super().__init__(**kwargs)
        self.delta = float(delta)

    def loss(self, out, y):
        return {"loss": torch.nn.functional.huber_loss(out, y, delta=self.delta)}
'''

CONFIGS = {
    "policy/swing.yaml": """
        # A user's policy: pushes along the sign of the first observed value.
        _target_: hx_user_options.SwingPolicy
        _partial_: true
        name: swing
        gain: 0.5
        seed: ${seed}
    """,
    "reward/spread.yaml": """
        # A user's reward: the members' spread of predicted next states.
        _target_: hx_user_options.SpreadReward
        name: spread
        power: 1.0
    """,
    "model/huber_ensemble.yaml": """
        # A user's model: hx's ensemble on the Huber loss (its sizes from model=ensemble).
        defaults:
          - ensemble
          - _self_
        _target_: hx_user_options.HuberEnsemble
        name: huber_ensemble
        delta: 0.5
    """,
}


@pytest.fixture
def user_options(tmp_path):
    """The plugin module in the job's working directory (tmp_path, where hx_run starts hx-run) and its
    configs in a search path of their own."""
    (tmp_path / "hx_user_options.py").write_text(PLUGIN)
    conf = tmp_path / "user_conf"
    for name, text in CONFIGS.items():
        (conf / name).parent.mkdir(parents=True, exist_ok=True)
        (conf / name).write_text(textwrap.dedent(text).lstrip())
    return [f"hydra.searchpath=[file://{conf}]", "env=acrobot", "method=disagreement", "policy=swing",
            "reward=spread", "model=huber_ensemble", "scale=smoke"]


def test_a_new_policy_reward_and_model_run_end_to_end(hx_run, user_options):
    # Half of smoke's 200 steps: the warm-up (50), the refits at 50 and 100, the policy acting between
    proc = hx_run(*user_options, "experiment.steps=100")
    runs = MlflowClient(hx_run.uri).search_runs(
        [e.experiment_id for e in MlflowClient(hx_run.uri).search_experiments()]
    )
    assert len(runs) == 1 and runs[0].info.status == "FINISHED", proc.stderr[-2000:]
    run = runs[0]
    assert (run.data.tags["policy"], run.data.tags["reward"], run.data.tags["model"]) == (
        "swing", "spread", "huber_ensemble")
    assert run.data.params["model.delta"] == "0.5" and run.data.params["policy.gain"] == "0.5"
    assert run.data.metrics["swing_refits"] >= 1  # the policy's update ran after the model's refits
    assert run.data.metrics["model_loss"] >= 0 and 0 < run.data.metrics["final_coverage"] <= 1


@pytest.mark.parametrize(
    "override, named",
    [("policy.gain=2.0", "policy.gain=2.0"), ("reward.power=-1", "reward.power=-1"),
     ("model.delta=0", "model.delta=0")],
)
def test_a_new_options_bad_value_is_refused_before_any_run(hx_run, user_options, override, named, tmp_path):
    proc = hx_run(*user_options, override, check=False)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert named in proc.stderr and "is not allowed: expected a number" in proc.stderr
    if (tmp_path / "mlflow.db").exists():  # nothing was logged
        assert (
            MlflowClient(hx_run.uri).search_runs(
                [e.experiment_id for e in MlflowClient(hx_run.uri).search_experiments()]
            )
            == []
        )
