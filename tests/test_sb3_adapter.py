"""The adapter to SB3 (hx.sb3) as a package of its own: its evaluation callback knows no experiment,
an agent saved under the adapter's old module names still loads, and a policy states its families."""
from __future__ import annotations

import base64
import json
import sys
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import torch

import hx.envs  # noqa: F401
from hx.core.params import ConfigError
from hx.policies.base import ExplorationPolicy, Policy
from hx.policies.finite import FinitePolicy
from hx.policies.mcts import MCTSPolicy
from hx.policies.random import RandomPolicy
from hx.policies.sac_imagination import ImaginationSAC
from hx.sb3 import batched_critic, explore_sac
from hx.sb3.eval_callback import EvalCallback, evaluate
from hx.sb3.explore_sac import AgentTerms
from hx.sb3.sac_agent import MOVED_MODULES, SAC_FAMILIES, SACSettings, load_sac, make_sac

SMALL = SACSettings(batch_size=16, hidden_sizes=[16, 16], buffer_size=500)


def cheetah():
    return gym.make("hx/HalfCheetah-v0", max_episode_steps=10)


class Sink:
    def __init__(self) -> None:
        self.logged: list[tuple[int, dict[str, float]]] = []

    def log_metrics(self, metrics: dict[str, float], step: int) -> None:
        self.logged.append((step, dict(metrics)))


class Upright:
    """A made-up episode metric: the share of observations whose first entry is >= 0."""

    def __init__(self) -> None:
        self.seen: list[float] = []

    def update(self, obs: np.ndarray) -> None:
        self.seen.append(float(obs[0] >= 0))

    def extra_values(self) -> dict[str, float]:
        return {"upright": float(np.mean(self.seen))}


def test_the_eval_callback_evaluates_on_the_callers_schedule_and_logs_to_the_sink():
    """Every ``every`` steps of the caller's count (offset + the agent's steps) and at ``total``; the
    values (the return, the metric's) at the caller's step; the curve kept; ``on_result`` told."""
    torch.manual_seed(0)
    agent = make_sac(cheetah(), SMALL, device="cpu", learning_starts=100)
    sink, told = Sink(), []
    callback = EvalCallback(cheetah(), every=4, episodes=2, seed=7, sink=sink, offset=3, total=13,
                            metric=Upright, on_result=told.append)
    agent.learn(total_timesteps=10, callback=[callback])  # the caller's steps 4 .. 13
    assert callback.steps == [4, 8, 12, 13] and [s for s, _ in sink.logged] == [4, 8, 12, 13]
    assert all(set(values) == {"eval/return", "eval/upright"} for _, values in sink.logged)
    assert told == callback.returns == [values["eval/return"] for _, values in sink.logged]
    assert all(0.0 <= values["eval/upright"] <= 1.0 for _, values in sink.logged)
    expected = float(np.mean(evaluate(agent, cheetah(), 2, seed=7)))  # the same seeded episodes, the trained agent
    assert callback.returns[-1] == pytest.approx(expected)


def test_an_agent_saved_under_the_old_module_names_still_loads(tmp_path, monkeypatch):
    """A zip written before the adapter moved names its policy class and features extractor by the
    modules of hx.policies; load_sac resolves them, and leaves no alias behind."""
    torch.manual_seed(0)
    agent = make_sac(cheetah(), SMALL, device="cpu", **AgentTerms().sac_kwargs())
    moved = {"hx.policies.batched_critic": batched_critic, "hx.policies.explore_sac": explore_sac}
    assert set(moved) == set(MOVED_MODULES)
    for old, module in moved.items():  # pickle the classes by their old names, as an earlier hx did
        monkeypatch.setitem(sys.modules, old, module)
    monkeypatch.setattr(batched_critic.BatchedCriticPolicy, "__module__", "hx.policies.batched_critic")
    monkeypatch.setattr(explore_sac.NormalizedStates, "__module__", "hx.policies.explore_sac")
    agent.save(tmp_path / "policy.zip")
    monkeypatch.undo()
    assert not set(MOVED_MODULES) & set(sys.modules)
    with zipfile.ZipFile(tmp_path / "policy.zip") as saved:
        data = json.loads(saved.read("data"))
    assert b"hx.policies.batched_critic" in base64.b64decode(data["policy_class"][":serialized:"])
    loaded = load_sac(tmp_path / "policy.zip")
    assert type(loaded.policy) is batched_critic.BatchedCriticPolicy
    assert isinstance(loaded.actor.features_extractor, explore_sac.NormalizedStates)
    obs = np.zeros(17, np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], agent.predict(obs, deterministic=True)[0])
    assert not set(MOVED_MODULES) & set(sys.modules)


def test_a_policy_states_its_families():
    """Policy itself handles no family: each base and each SAC-based policy says which it handles."""
    assert Policy.families == ()
    assert ExplorationPolicy.families == ("continuous",) and FinitePolicy.families == ("discrete",)
    assert ImaginationSAC.families == SAC_FAMILIES and MCTSPolicy.families == ("discrete",)
    assert set(RandomPolicy.families) == {"discrete", "continuous"}
    with pytest.raises(ConfigError, match="policy=sac_imagination trains SAC: SB3's SAC needs continuous"):
        ImaginationSAC.check_choices("sac_imagination", family="discrete", env="chain", model="ensemble",
                                     reward="variance", reward_cls=None)

    class Unstated(Policy):
        pass

    with pytest.raises(ConfigError, match="states no env family"):
        Unstated.check_choices("unstated", family="continuous", env="acrobot", model=None, reward=None,
                               reward_cls=None)
