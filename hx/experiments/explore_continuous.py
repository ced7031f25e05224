"""Pure exploration on a continuous env [supp A.2, A.3; max]:

act with the policy (uniformly random for the first ``warmup_steps``), store the transition, refit
the model every k steps and retrain the policy on it, log the coverage metric with step = env
steps; at the end save the exploration buffer, the final policy and the trained model (``model.pt``,
hx.models.artifact) as artifacts.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from omegaconf import DictConfig

import hx.envs  # noqa: F401  (registers hx/ envs)
from hx.core.buffer import TransitionBuffer
from hx.core.checkpoint import Resume
from hx.core.config import build, build_with, env_kwargs, is_set
from hx.core.nonfinite import Diverged
from hx.core.paths import hx_dir
from hx.core.rng_state import env_rng_state, set_env_rng_state
from hx.core.utils import flat_dim, resolve_device, seed_everything
from hx.envs.coverage import BinCoverage
from hx.envs.wrappers import RecordTransitions
from hx.experiments.contracts import ExploreContinuousContract
from hx.experiments.recorder import Curves, Recorder, learners_of
from hx.experiments.video import Videos, videos_for
from hx.models.artifact import MODEL_FILE, learner_entries, save_learners
from hx.sb3.logger import DEFAULT_EVERY, TrainLog
from hx.store.tracking import Run


class ExploreContinuous(ExploreContinuousContract):
    """``experiment=explore`` on a continuous env (``conf/family/continuous.yaml``): counted in env
    steps, a random warm-up first. Its run explores (:func:`explore_continuous_env`, below) and logs
    what the exploration left (:func:`save_exploration`)."""

    @classmethod
    def env_steps(cls, cfg: DictConfig) -> int:
        return int(cfg.experiment.steps)

    @classmethod
    def run(cls, cfg: DictConfig, mlflow_run: Run, out_dir: Path, resume: Resume | None = None) -> float:
        """Pure exploration: explore for ``experiment.steps``, log the results; the final coverage."""
        # videos_for renders a frame before seeding: a machine that cannot fails here, before any compute
        videos = videos_for(cfg, mlflow_run, out_dir)
        seed_everything(cfg.seed)
        exp = cfg.experiment
        found = explore_continuous_env(cfg, mlflow_run, steps=exp.steps, warmup_steps=exp.warmup_steps,
                                       log_every=exp.log_every, resume=resume)
        return save_exploration(found, cfg, mlflow_run, out_dir, videos)["coverage"]


@dataclass
class Exploration:
    """What an exploration stage leaves: the policy, the buffer, the metric and its curves, and what
    learned from the buffer (hx.models.artifact.learner_entries: saved as ``model.pt``)."""

    policy: Any
    buffer: TransitionBuffer
    metric: BinCoverage
    curves: Curves
    steps: int
    learners: dict = field(default_factory=dict)


def explore_continuous_env(cfg: DictConfig, mlflow_run: Run, *, steps: int, warmup_steps: int, log_every: int,
                           resume: Resume | None = None) -> Exploration:
    """Explore a continuous env for ``steps``: build env, metric, model, reward and policy from the
    config, act and record every transition (refitting when due) until the last step, close the env.

    With ``resume``, the loop checkpoints at episode ends when due (hx's own loop, :func:`drive`, or
    SB3's ``learn`` through hx.sb3.checkpoint_callback) and continues from the checkpoint it is given."""
    # Setup: the env, its metric, the model and reward that learn from the buffer, the policy.
    device = resolve_device(cfg.device)
    env = gym.make(cfg.env.id, **env_kwargs(cfg.env))
    metric = build(cfg.env.metric)
    obs_dim, act_dim = flat_dim(env.observation_space), flat_dim(env.action_space)

    model = build(cfg.model, obs_dim=obs_dim, act_dim=act_dim, device=device) if is_set(cfg.model) else None
    reward = None
    if is_set(cfg.reward):
        reward = build_with(cfg.reward, obs_dim=obs_dim, device=device)
    train_log = TrainLog(mlflow_run, cfg.experiment.get("train_log_every", DEFAULT_EVERY))
    policy = build_with(cfg.policy, observation_space=env.observation_space, action_space=env.action_space,
                        model=model, reward=reward, device=device, train_log=train_log)
    learners = learners_of(model, reward)

    # The recorder sees every transition of the tapped env: buffer, refits, metric, logged curves.
    buffer = TransitionBuffer(obs_dim, act_dim, device=device, capacity=steps)
    recorder = Recorder(buffer, metric, learners, on_refit=policy.update,
                        warmup_steps=warmup_steps, log_every=log_every, total_steps=steps, mlflow_run=mlflow_run,
                        retrain_each_episode=policy.retrain_each_episode)
    tapped = RecordTransitions(env, recorder)
    # The loop: the policy's own (SB3's learn) or hx's.
    try:
        if policy.drives_env:
            _policy_drives(tapped, policy, recorder, steps=steps, warmup_steps=warmup_steps, resume=resume)
        else:
            _hx_drives(env, tapped, policy, recorder, steps=steps, warmup_steps=warmup_steps, seed=cfg.seed,
                       resume=resume)
    finally:
        recorder.close()
        env.close()
    # End: what the exploration leaves.
    entries = learner_entries(model, cfg.model, reward, cfg.reward,
                              model_kwargs={"obs_dim": obs_dim, "act_dim": act_dim},
                              reward_kwargs={"obs_dim": obs_dim})
    return Exploration(policy, buffer, metric, recorder.curves, recorder.step, entries)


def _policy_drives(tapped: gym.Env, policy, recorder: Recorder, *, steps: int, warmup_steps: int,
                   resume: Resume | None) -> None:
    """The policy's own loop (SB3's ``learn``) steps the env; it restores a resumed run's state."""
    resumed = resume.saved if resume is not None and resume.resumed else None

    def restore() -> None:  # the policy's loop calls it when resumed
        assert resume is not None and resumed is not None
        recorder.set_state(resumed["recorder"])
        set_env_rng_state(tapped, resumed["env"])
        resume.restore_rng()

    policy.run(tapped, steps=steps, warmup_steps=warmup_steps,
               checkpoint=None if resume is None else resume.checkpoints.at_boundary,
               snapshot=lambda: {"recorder": recorder.get_state()}, resumed=resumed, restore=restore)


def _hx_drives(env: gym.Env, tapped: gym.Env, policy, recorder: Recorder, *, steps: int, warmup_steps: int,
               seed: int, resume: Resume | None) -> None:
    """hx's loop (:func:`drive`) steps the env, checkpointing at episode ends when due; a diverged fit's
    message names the state saved for it."""
    start = 0
    if resume is not None and resume.resumed:
        recorder.set_state(resume.saved["recorder"])
        policy.set_state(resume.saved["policy"])
        env.reset()  # a fresh env must be reset once (untapped: nothing is recorded); the
        # generators set below make the next reset the one the stopped run would have made
        set_env_rng_state(tapped, resume.saved["env"])
        resume.restore_rng()
        start = recorder.step

    def at_episode_end(step: int) -> None:
        if resume is not None:
            resume.checkpoints.at_boundary(step, lambda: {
                "recorder": recorder.get_state(), "policy": policy.get_state(), "env": env_rng_state(tapped)})

    try:
        drive(tapped, policy, steps=steps, warmup_steps=warmup_steps, seed=seed, start=start,
              at_episode_end=at_episode_end)
    except Diverged as err:
        if resume is not None:
            saved = resume.checkpoints.save_failed(recorder.step, {
                "recorder": recorder.get_state(), "policy": policy.get_state()})
            err.args = (f"{err} (its state: {saved})",)
        raise


def drive(env: gym.Env, policy, *, steps: int, warmup_steps: int, seed: int, start: int = 0,
          at_episode_end: Callable[[int], None] | None = None) -> None:
    """Step ``env`` for ``steps`` real steps: random actions first, then ``policy.act(obs)``.

    ``at_episode_end(t)`` is called after the step that ended an episode (``t`` steps done), before
    the reset. ``start > 0`` continues a run stopped at such a point: the env's generators must
    already be those of that moment; the first reset is then unseeded."""
    if start == 0:
        env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed if start == 0 else None)
    for t in range(start, steps):
        action = env.action_space.sample() if t < warmup_steps else policy.act(obs)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            if at_episode_end is not None and t + 1 < steps:
                at_episode_end(t + 1)
            obs, _ = env.reset()


def save_exploration(found: Exploration, cfg: DictConfig, mlflow_run: Run, out_dir: Path,
                     videos: Videos | None = None) -> dict[str, float]:
    """Log the final metric values, the buffer, the policy, the trained model (``model.pt``) and the
    figures (and, with ``videos``, an episode of the final policy); returns the final values."""
    from hx.experiments.plots import coverage_figure, grid_figure, positions_figure, save_figure  # matplotlib: here

    metric, buffer, policy = found.metric, found.buffer, found.policy
    final = metric.values()
    mlflow_run.log_metrics({f"final_{k}": v for k, v in final.items()}, step=found.steps)
    files = hx_dir(out_dir)
    files.mkdir(parents=True, exist_ok=True)
    mlflow_run.log_artifact(save_buffer(buffer, files / "buffer.npz"))
    saved = policy.save(files / "policy.zip")
    if saved is not None:
        mlflow_run.log_artifact(saved)
    model_file = save_learners(files / MODEL_FILE, found.learners, buffer.tensors())
    if model_file is not None:
        mlflow_run.log_artifact(model_file)
    title = f"{cfg.method.name} on {cfg.env.name} (seed {cfg.seed})"
    curves = {"coverage": [v["coverage"] for v in found.curves.values]}
    figures = {
        "coverage.png": coverage_figure(curves, title, xlabel="environment steps", x=found.curves.steps),
        "visits.png": grid_figure(metric.grid(), metric.axes, title, extent=metric.extent),
    }
    positions = metric.positions(buffer.tensors()[2].cpu().numpy())
    if positions is not None:
        figures["positions.png"] = positions_figure(positions, title, metric.layout())
    for name, figure in figures.items():
        save_figure(figure, files / name)
        mlflow_run.log_artifact(files / name)
    if videos is not None:
        videos.record(policy.act, "explore")
    shown = ", ".join(f"{k} {v:.3g}" for k, v in final.items())
    kept = ["buffer"] + (["policy"] if saved else []) + ([f"{MODEL_FILE} ({', '.join(found.learners)})"]
                                                          if model_file else [])
    print(f"[hx] {cfg.method.name} on {cfg.env.name}: {shown} after {found.steps} env steps; "
          f"{', '.join(kept)} saved as run artifacts")
    return final


def save_buffer(buffer: TransitionBuffer, path: Path) -> Path:
    """The exploration buffer as ``.npz`` with arrays obs, act, next_obs (N, ...)."""
    obs, act, next_obs = (t.cpu().numpy() for t in buffer.tensors())
    np.savez_compressed(path, obs=obs, act=act, next_obs=next_obs)
    return path
