"""Training diagnostics (hx.sb3.logger) and videos (hx.experiments.video): the SB3 -> MLflow
writer's names, steps and throttle, the keys' start-up checks, and one smoke transfer whose run holds
both stages' SAC metrics and a video of each policy."""
from __future__ import annotations

import importlib.util

import gymnasium as gym
import numpy as np
import pytest
from mlflow.tracking import MlflowClient
from store_template import seed_store

from hx.cli.validation import validate
from hx.core.config import ConfigError
from hx.policies.sac_reward import RewardMeans
from hx.sb3.logger import DumpWhenDue, MLflowOutputFormat, TrainLog
from hx.sb3.sac_agent import SACSettings, make_sac

HAS_MOVIEPY = importlib.util.find_spec("moviepy") is not None


class FakeRun:
    """What the writer needs of hx.store.tracking.Run: log_metrics(metrics, step)."""

    def __init__(self) -> None:
        self.logged: list[tuple[int, dict[str, float]]] = []

    def log_metrics(self, metrics: dict[str, float], step: int) -> None:
        self.logged.append((step, dict(metrics)))


def test_train_values_are_namespaced_by_role_hx_namespaces_kept_and_sb3s_console_keys_dropped():
    run = FakeRun()
    writer = MLflowOutputFormat(run, "sac/task", every=100)
    values = {"train/actor_loss": 1.5, "train/n_updates": 3, "psne/noise_std": np.float32(0.25),
              "rnd_bonus/bonus": 0.5, "time/fps": 50, "rollout/ep_rew_mean": 3.0, "train/note": "text",
              "train/hidden": 2.0}
    excluded = {k: ("",) for k in values} | {"train/n_updates": ("tensorboard",), "train/hidden": ("mlflow",)}
    writer.write(values, excluded, step=7)
    assert run.logged == [(7, {"sac/task/actor_loss": 1.5, "sac/task/n_updates": 3.0, "psne/noise_std": 0.25,
                               "rnd_bonus/bonus": 0.5})]


def test_the_writer_logs_at_most_once_per_interval_and_an_empty_dump_uses_none():
    run = FakeRun()
    writer = MLflowOutputFormat(run, "sac/explore", every=100)
    writer.write({"time/fps": 10.0}, {}, step=5)  # nothing trained yet: nothing logged, still due
    assert run.logged == [] and writer.due(6)
    for step in (10, 50, 99, 100, 150, 199, 230, 420, 421):
        writer.write({"train/actor_loss": float(step)}, {}, step=step)
    assert [(s, m["sac/explore/actor_loss"]) for s, m in run.logged] == [(10, 10.0), (100, 100.0), (230, 230.0),
                                                                          (420, 420.0)]


def test_the_step_is_the_jobs_env_step_offset_by_what_came_before_the_agent():
    run = FakeRun()
    writer = MLflowOutputFormat(run, "sac/task", every=100, offset=300)  # explored and warmed: 300 steps
    for step in (1, 50, 100, 150):
        writer.write({"train/critic_loss": 1.0}, {}, step=step)
    assert [s for s, _ in run.logged] == [301, 400]


def test_a_bad_interval_is_refused_naming_the_key():
    with pytest.raises(ConfigError, match=r"experiment.train_log_every=0 .*integer >= 1"):
        TrainLog(FakeRun(), 0)
    assert TrainLog(None, 10).writer("sac/task") is None  # no run: the agent logs into nothing


def test_inside_sb3s_learn_values_are_dumped_every_interval_whatever_the_episode_length():
    run = FakeRun()
    writer = MLflowOutputFormat(run, "sac/explore", every=20)
    env = gym.make("Pendulum-v1")  # 200-step episodes: SB3's own episode-end dumps would never come
    env.action_space.seed(0)
    agent = make_sac(env, SACSettings(batch_size=16, hidden_sizes=[8], buffer_size=100), device="cpu",
                     learning_starts=10, log=writer)
    agent.learn(total_timesteps=60, callback=[DumpWhenDue(writer)], log_interval=None)
    steps = [s for s, _ in run.logged]
    assert 10 < steps[0] < 20 and steps[1:] == [20, 40, 60]
    assert {"sac/explore/actor_loss", "sac/explore/critic_loss", "sac/explore/ent_coef",
            "sac/explore/learning_rate", "sac/explore/n_updates"} <= set(run.logged[-1][1])


def test_reward_means_give_the_unscaled_mean_since_the_last_read():
    env = RewardMeans(gym.wrappers.TransformReward(gym.make("Pendulum-v1"), lambda r: 2.0), scale=2.0)
    env.reset(seed=0)
    assert env.take_mean() is None
    for _ in range(3):
        env.step(env.action_space.sample())
    assert env.take_mean() == pytest.approx(1.0) and env.take_mean() is None


@pytest.mark.parametrize("overrides, text", [
    (["env=chain", "experiment.video=true"], r"experiment.video=True is not allowed: env=chain cannot render"),
    (["env=halfcheetah", "experiment.train_log_every=0"], r"experiment.train_log_every=0 .*integer >= 1"),
    (["env=halfcheetah", "experiment.video=yes"], r"experiment.video='yes' .*true or false"),
    (["env=halfcheetah", "experiment.video_length=-1"], r"experiment.video_length=-1 .*integer >= 0"),
])
def test_diagnostics_keys_are_checked_at_start_up(compose_cfg, overrides, text):
    with pytest.raises(ConfigError, match=text):
        validate(compose_cfg(overrides))


def test_a_smoke_transfer_logs_both_stages_sac_metrics_and_a_video_of_each_policy(compose_cfg, tmp_path,
                                                                                monkeypatch):
    from hx.run.job import Job
    from hx.run.lifecycle import run_tracked

    uri = f"sqlite:///{seed_store(tmp_path / 'mlflow.db')}"
    monkeypatch.chdir(tmp_path)
    video = ["experiment.video=true", "experiment.video_length=5"] if HAS_MOVIEPY else []
    # Half of smoke's stages, short evaluations, the losses throttled to one value per 25 steps
    cfg = compose_cfg(["env=halfcheetah", "method=disagreement", "scale=smoke", f"tracking.uri={uri}",
                       "env.max_episode_steps=50", "experiment.train_log_every=25", "experiment.steps=100",
                       "transfer.warmup_steps=50", "transfer.total_steps=250", "transfer.eval_every=50", *video])
    validate(cfg)
    run_tracked(cfg, Job.current())
    client = MlflowClient(uri)
    run = client.search_runs([client.get_experiment_by_name("hx").experiment_id])[0]

    def steps(key):
        return [m.step for m in client.get_metric_history(run.info.run_id, key)]

    explore_steps, task_steps = steps("sac/explore/actor_loss"), steps("sac/task/actor_loss")
    # exploration: 100 steps, retrained after every refit; the task agent: after 100 + 50 warm-up, to 250
    assert explore_steps and all(0 < s <= 100 for s in explore_steps)
    assert task_steps and all(150 < s <= 250 for s in task_steps) and task_steps[-1] == 250
    for key in ("critic_loss", "ent_coef", "learning_rate", "n_updates"):
        assert steps(f"sac/task/{key}") == task_steps
    assert len(explore_steps) <= 100 // 25 + 1 and len(task_steps) <= 100 // 25 + 1  # throttled
    assert steps("model_loss") and steps("imagined_reward")  # the continuous loop's fit loss and reward mean
    if not HAS_MOVIEPY:
        pytest.skip("moviepy is not installed: the video half of this test did not run (pip install 'hx[video]')")
    videos = {a.path: a.file_size for a in client.list_artifacts(run.info.run_id, "video")}
    assert set(videos) == {"video/explore-episode-0.mp4", "video/task-episode-0.mp4"}
    assert all(size > 0 for size in videos.values())


@pytest.mark.skipif(not HAS_MOVIEPY, reason="moviepy is not installed (pip install 'hx[video]')")
def test_a_video_has_the_frames_asked_for_and_draws_nothing_from_the_runs_generators(tmp_path):
    import torch

    import hx.envs  # noqa: F401  (registers hx/ envs)
    from hx.experiments.video import Videos

    class Artifacts(FakeRun):
        def log_artifact(self, path, artifact_path=None):
            self.logged.append((artifact_path, path))

    run = Artifacts()
    videos = Videos(lambda **kw: gym.make("hx/HalfCheetah-v0", **kw), video_length=4, folder=tmp_path, mlflow_run=run,
                    seed=0)
    space = gym.make("hx/HalfCheetah-v0").action_space
    torch.manual_seed(1), np.random.seed(1)
    expected = torch.randn(3), np.random.randn(3)
    torch.manual_seed(1), np.random.seed(1)
    path = videos.record(lambda obs: np.tanh(torch.randn(space.shape).numpy() + np.random.randn(*space.shape)), "task")
    assert torch.equal(torch.randn(3), expected[0]) and np.array_equal(np.random.randn(3), expected[1])
    assert run.logged == [("video", path)] and path.name == "task-episode-0.mp4"
    import imageio.v2 as imageio

    assert imageio.get_reader(str(path)).count_frames() == 4  # the reset's frame and three steps'


def test_a_resumed_run_writes_on_the_uninterrupted_runs_intervals():
    run = FakeRun()
    run.logged_steps = {"sac/task/actor_loss": 302, "coverage": 390}  # what hx.store.tracking.Run found when reopening
    writer = MLflowOutputFormat(run, "sac/task", every=50)  # resumed at step 330
    for step in (331, 349, 351):
        writer.write({"train/actor_loss": 1.0}, {}, step=step)
    assert [s for s, _ in run.logged] == [351]  # 302 already held interval 300-349
