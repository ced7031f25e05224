"""Policy transfer: actor initialization, warm-up rollouts, evaluation, and the experiment end to end."""
from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
import torch
from mlflow.tracking import MlflowClient
from store_template import seed_store

import hx.envs  # noqa: F401
from hx.cli.validation import validate
from hx.core.config import ConfigError
from hx.run.job import Job
from hx.run.lifecycle import run_tracked
from hx.sb3.eval_callback import evaluate
from hx.sb3.sac_agent import SACSettings, make_sac
from hx.sb3.warm_start import init_actor_from, roll_into_buffer

SMALL = SACSettings(batch_size=16, hidden_sizes=[16, 16], buffer_size=500)


def cheetah(**kw):
    return gym.make("hx/HalfCheetah-v0", max_episode_steps=30, **kw)


def test_the_task_actor_starts_as_the_exploration_actor_and_the_critics_stay_fresh():
    torch.manual_seed(0)
    source, task = make_sac(cheetah(), SMALL, device="cpu"), make_sac(cheetah(), SMALL, device="cpu")
    critic_before = {k: v.clone() for k, v in task.critic.state_dict().items()}
    init_actor_from(task, source)
    for key, value in source.actor.state_dict().items():
        torch.testing.assert_close(task.actor.state_dict()[key], value)
    for key, value in task.critic.state_dict().items():
        torch.testing.assert_close(value, critic_before[key])
    obs = np.zeros(17, np.float32)
    assert np.allclose(task.predict(obs, deterministic=True)[0], source.predict(obs, deterministic=True)[0])
    wider = make_sac(cheetah(), SACSettings(batch_size=16, hidden_sizes=[32, 32], buffer_size=500), device="cpu")
    with pytest.raises(ValueError, match="hidden_sizes"):
        init_actor_from(wider, source)


def test_warm_up_rolls_the_frozen_policy_into_the_empty_buffer():
    source, task = make_sac(cheetah(), SMALL, device="cpu"), make_sac(cheetah(), SMALL, device="cpu")
    actor_before = {k: v.clone() for k, v in source.actor.state_dict().items()}
    returns = roll_into_buffer(source, cheetah(), task, steps=70, seed=3)
    assert task.replay_buffer.pos == 70 and len(returns) == 2  # two 30-step episodes ended
    assert np.isfinite(returns).all()
    assert task.replay_buffer.timeouts[:70].sum() == 2  # truncations, so SB3 still bootstraps
    assert np.abs(task.replay_buffer.actions[:70]).max() <= 1
    for key, value in source.actor.state_dict().items():  # frozen
        torch.testing.assert_close(value, actor_before[key])


def test_evaluation_replays_the_same_episodes():
    agent = make_sac(cheetah(), SMALL, device="cpu")
    first, second = evaluate(agent, cheetah(), 2, seed=5), evaluate(agent, cheetah(), 2, seed=5)
    assert first == second and len(first) == 2
    seen = []
    assert evaluate(agent, cheetah(), 2, seed=5, observe=seen.append) == first
    assert len(seen) == 2 * 31  # every observation of both 30-step episodes, the first and the last included


@pytest.fixture
def transfer(compose_cfg, tmp_path, monkeypatch):
    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"
    monkeypatch.chdir(tmp_path)

    def _transfer(*overrides):
        # 100-step episodes: every evaluation rolls out whole episodes, and these tests count steps, not returns
        cfg = compose_cfg(["env=halfcheetah", "scale=smoke", "env.max_episode_steps=100", f"tracking.uri={uri}",
                           *overrides])
        validate(cfg)
        run_tracked(cfg, Job.current())
        client = MlflowClient(uri)
        runs = client.search_runs([client.get_experiment_by_name("hx").experiment_id], order_by=["start_time DESC"])
        return client, runs[0]

    return _transfer


@pytest.fixture
def task_start(monkeypatch):
    """What the task agent holds when its training starts: ``buffer``, the transitions in its buffer
    (with warm-up, transfer.warmup_steps of the frozen exploration policy; without, none), and
    ``actor_matches``, whether its actor is the exploration policy's at the transfer."""
    from stable_baselines3 import SAC

    from hx.sb3 import warm_start

    seen: dict = {}
    seen_source: dict = {}
    original_learn, original_init = SAC.learn, warm_start.init_actor_from

    def learn(self, *args, **kwargs):
        if "actor" in seen_source and "buffer" not in seen:  # the task agent (after the transfer)
            seen["buffer"] = self.replay_buffer.size()
            seen["actor_matches"] = all(
                torch.equal(a, b)
                for a, b in zip(self.actor.state_dict().values(), seen_source["actor"].values(), strict=True)
            )
        return original_learn(self, *args, **kwargs)

    def init_actor_from(task, source):
        seen_source["actor"] = {k: v.clone() for k, v in source.actor.state_dict().items()}
        original_init(task, source)

    monkeypatch.setattr("hx.experiments.transfer.init_actor_from", init_actor_from)
    monkeypatch.setattr(SAC, "learn", learn)
    return seen


def steps_of(client, run, key):
    return [m.step for m in client.get_metric_history(run.info.run_id, key)]


def test_halfcheetah_runs_the_transfer_by_default_with_warm_up(transfer, task_start):
    client, run = transfer("method=disagreement")
    assert task_start["buffer"] == 100  # transfer.warmup_steps of the frozen exploration policy
    assert task_start["actor_matches"]  # training starts from the exploration policy's actor
    assert run.info.status == "FINISHED" and run.data.tags["experiment"] == "transfer"
    assert steps_of(client, run, "coverage")[-1] == 200  # the exploration stage
    # evaluated after exploration (200) and warm-up (100), then every 100 steps up to total_steps
    assert steps_of(client, run, "eval/return") == [300, 400, 500]
    returns = [m.value for m in client.get_metric_history(run.info.run_id, "eval/return")]
    assert run.data.metrics["final_return"] == returns[-1] and run.data.metrics["best_return"] == max(returns)
    # beside each return, the share of the evaluation's steps the cheetah spent on its back
    flipped = client.get_metric_history(run.info.run_id, "eval/upside_down")
    assert [m.step for m in flipped] == [300, 400, 500] and all(0.0 <= m.value <= 1.0 for m in flipped)
    artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"buffer.npz", "policy.zip", "task_policy.zip", "returns.png"} <= artifacts


def test_without_warm_up_only_the_parameters_move(transfer, task_start):
    client, run = transfer("method=disagreement", "transfer.warmup=false")
    assert steps_of(client, run, "eval/return") == [200, 300, 400, 500]
    assert task_start["buffer"] == 0 and task_start["actor_matches"]  # an empty buffer, the actor carried over


def test_a_task_budget_gives_the_explorer_as_many_task_steps_as_the_baseline(transfer):
    # Half of smoke's stages (what is counted is which steps are, not how many): 100 steps of
    # exploration, 50 of warm-up, 250 task steps, evaluated every 50 in 50-step episodes.
    shorter = ["experiment.steps=100", "transfer.warmup_steps=50", "transfer.total_steps=250",
               "transfer.eval_every=50", "env.max_episode_steps=50"]
    client, ours = transfer("method=disagreement", "transfer.budget=task", *shorter)
    # exploration (100) is not counted: warm-up (50) and training end at 100 + total_steps (250)
    assert steps_of(client, ours, "eval/return") == [150, 200, 250, 300, 350]
    assert steps_of(client, ours, "final_return") == [350]
    client, sac = transfer("method=sac", "transfer.budget=task", *shorter)  # no exploration: as budget=total
    assert steps_of(client, sac, "eval/return") == [0, 50, 100, 150, 200, 250]
    # the last evaluations of both are at the same task step (env step minus exploration steps)
    assert [s - 100 for s in steps_of(client, ours, "eval/return")[-3:]] == steps_of(client, sac, "eval/return")[-3:]


@pytest.mark.parametrize("method", ["sac", "psne", "rnd_bonus"])
def test_the_baselines_without_exploration_train_the_task_agent_alone(transfer, method):
    # 100 of smoke's 500 steps, 50 of them random warm-up, 50-step episodes: evaluated before
    # training and every 50 steps after, as every 100 at 500
    client, run = transfer(f"method={method}", "transfer.total_steps=100", "transfer.warmup_steps=50",
                           "transfer.eval_every=50", "env.max_episode_steps=50")
    assert run.info.status == "FINISHED"
    assert steps_of(client, run, "coverage") == []
    assert steps_of(client, run, "eval/return") == [0, 50, 100]
    assert run.data.params["transfer.agent.learning_rate"] == "0.0003"  # SAC v1 (Table 1)


def test_an_earlier_exploration_run_is_reused(transfer):
    # Half of smoke's stages: 100 steps explored, 50 of warm-up, 250 in all, evaluated every 50
    client, explored = transfer("method=disagreement", "experiment=explore", "experiment.steps=100")
    client, run = transfer("method=disagreement", f"experiment.explore_run_id={explored.info.run_id}",
                           "experiment.steps=100", "transfer.warmup_steps=50", "transfer.total_steps=250",
                           "transfer.eval_every=50", "env.max_episode_steps=50")
    assert run.info.run_id != explored.info.run_id
    assert steps_of(client, run, "coverage") == []  # nothing explored again
    assert steps_of(client, run, "eval/return") == [150, 200, 250]  # from the earlier run's 100 steps
    assert run.data.tags["explore_run_id"] == explored.info.run_id


def test_a_missing_or_unfit_exploration_run_fails_before_any_run_opens(transfer, tmp_path):
    with pytest.raises(
        ConfigError, match="explore_run_id='nope' is not allowed: expected the id of an exploration run"
    ):
        transfer("method=disagreement", "experiment.explore_run_id=nope")
    client = MlflowClient(f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("hx")
    assert experiment is None or client.search_runs([experiment.experiment_id]) == []
    client, other = transfer("env=acrobot", "experiment=explore", "method=random", "experiment.steps=60")
    with pytest.raises(
        ConfigError, match="expected an exploration run of env=halfcheetah; that run explored env=acrobot"
    ):
        transfer("method=disagreement", f"experiment.explore_run_id={other.info.run_id}")
    assert [r.info.run_id for r in client.search_runs([other.info.experiment_id])] == [other.info.run_id]


@pytest.mark.parametrize(
    "overrides,text",
    [
        (["env=chain", "experiment=transfer"], "env=chain"),
        (["env=halfcheetah", "method=random"], "experiment=explore"),
        (["env=acrobot", "method=sac", "experiment=explore"], "policy='none' is not allowed: experiment=explore needs"),
        (["env=halfcheetah", "method=psne", "task_agent.adaptation=1"], "task_agent.adaptation=1 is not allowed"),
        (["env=halfcheetah", "method=ours", "task_agent=rnd_bonus"],
         "task_agent=rnd_bonus adds the bonus of hx.rewards.rnd.RND"),
        (["env=halfcheetah", "transfer.eval_every=0"], "transfer.eval_every=0"),
        (["env=halfcheetah", "scale=smoke", "method=ours", "transfer.total_steps=300"],
         "transfer.total_steps=300 is not allowed: expected more than the exploration (200) and warm-up (100)"),
    ],
)
def test_transfer_mismatches_fail_at_start_up(compose_cfg, overrides, text):
    with pytest.raises(ConfigError, match=re.escape(text)):
        validate(compose_cfg(overrides))
