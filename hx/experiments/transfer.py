"""Policy transfer [supp A.4]: explore (or reuse an exploration run), then train a fresh SB3 SAC on the
env's external reward with its actor initialized from the exploration policy.

With warm-up, the frozen exploration policy first fills the fresh agent's empty buffer for
``transfer.warmup_steps``; without, only the parameters move. The SAC baseline (``method=sac``) has no
exploration stage; its warm-up is uniformly random steps; ``method=psne`` is that baseline acting
with parameter-space noise on its actor. All steps - exploration, warm-up and
training - count towards ``transfer.total_steps`` (``transfer.budget=total``; with ``budget=task`` only the
warm-up and training do, so every arm gets the same task updates); the deterministic policy is evaluated every
``transfer.eval_every`` env steps (``eval/return``, step = env steps). Both stages' SACs log their
training diagnostics (``sac/explore/*``, ``sac/task/*``, every ``experiment.train_log_every`` env
steps; docs/diagnostics.md); with ``experiment.video``, an episode of each policy goes under ``video/``.
"""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from omegaconf import DictConfig

import hx.envs  # noqa: F401  (registers hx/ envs)
from hx.core.checkpoint import Resume
from hx.core.config import ConfigError, build, build_with, env_kwargs, is_set
from hx.core.paths import hx_dir
from hx.core.rng_state import set_env_rng_state
from hx.core.utils import flat_dim, resolve_device, seed_everything
from hx.experiments.contracts import TransferContract
from hx.experiments.explore_continuous import explore_continuous_env, save_exploration
from hx.experiments.video import Videos, videos_for
from hx.sb3.checkpoint_callback import LearnCheckpoints
from hx.sb3.eval_callback import EvalCallback
from hx.sb3.explore_sac import set_state_normalization, state_normalization
from hx.sb3.logger import DEFAULT_EVERY, DumpWhenDue, TrainLog, sb3_logger
from hx.sb3.progress_callback import ProgressBar
from hx.sb3.sac_agent import SAC, SACSettings, learn, load_sac, make_sac
from hx.sb3.sac_state import load_agent_state
from hx.sb3.warm_start import init_actor_from, roll_into_buffer
from hx.store.tracking import Run

EVAL_SEED_OFFSET = 10_000  # evaluation episodes use seeds seed + 10000, + 10001, ...
class Transfer(TransferContract):
    """``experiment=transfer`` [supp A.4]: explore (or reuse ``experiment.explore_run_id``), then
    train the task agent (``task_agent``) on the env's reward from the exploration policy's actor.
    Its keys' rules and checks are its contract's (:class:`hx.experiments.contracts.TransferContract`)."""

    @classmethod
    def env_steps(cls, cfg: DictConfig) -> int:
        task_only = cfg.transfer.budget == "task" and is_set(cfg.policy) and not cfg.experiment.explore_run_id
        return int(cfg.transfer.total_steps) + (int(cfg.experiment.steps) if task_only else 0)

    @classmethod
    def run(cls, cfg: DictConfig, mlflow_run: Run, out_dir: Path, resume: Resume | None = None) -> float:
        """Explore (unless the method has no exploration policy), transfer, train, evaluate.

        Both stages checkpoint (exploration as pure exploration does; the task training inside SB3's
        ``learn``, hx.sb3.checkpoint_callback); a resumed run continues the stage it was stopped in."""
        # videos_for renders a frame before seeding: a machine that cannot fails here, before any compute
        videos = videos_for(cfg, mlflow_run, out_dir)
        seed_everything(cfg.seed)
        device = resolve_device(cfg.device)
        exp, tr = cfg.experiment, cfg.transfer
        training = resume.saved if resume is not None and resume.resumed and "task" in resume.saved else None
        # Stage 1, exploration: run it, reuse an earlier run's, or none (method=sac); skipped when resumed after it.
        # stats: the exploration agent's state normalization (mean, std), which the task agent keeps, frozen
        source, explored, warmed, stats, normalized = _exploration(cfg, mlflow_run, out_dir, resume, training, videos,
                                                                   device)
        # Stage 2, setup: the task env and agent, checkpointed inside SB3's learn when resumable.
        settings = SACSettings.create(tr.agent)
        make_env = lambda: gym.make(cfg.env.id, **env_kwargs(cfg.env))  # noqa: E731
        env = make_env()
        task = build_with(cfg.task_agent)  # how the task agent learns: plain SAC, PSNE, SAC + RND bonus
        env = _task_env(env, cfg, task, settings, device)
        if training is None:
            env.action_space.seed(cfg.seed)
        random_warmup = tr.warmup_steps if (tr.warmup and not is_set(cfg.policy)) else 0
        evaluations: EvalCallback | None = None
        checkpointing = None
        if resume is not None:
            def snapshot() -> dict:  # called inside learn, once the evaluations exist
                assert evaluations is not None
                return {"task": {
                    "explored": explored, "warmed": warmed, "normalized_states": normalized,
                    "evaluations": {"steps": list(evaluations.steps), "returns": list(evaluations.returns)},
                    "task_agent": task.get_state()}}

            checkpointing = LearnCheckpoints(resume.checkpoints.at_boundary, snapshot=snapshot,
                                             step=lambda n: explored + warmed + n)
            env = checkpointing.wrap(env)
        agent = make_sac(env, settings, device=device, learning_starts=random_warmup, cls=task.sac_class,
                         normalized_states=normalized, **task.sac_kwargs())
        # The transfer: the exploration actor's weights, then (with warm-up) its rollouts into the buffer.
        if source is not None:
            init_actor_from(agent, source)  # with the normalizer the actor was trained behind
            if stats is not None:
                set_state_normalization(agent, *stats)  # the critics read the same states
            if tr.warmup:
                roll_into_buffer(source, env, agent, tr.warmup_steps, seed=cfg.seed)
                warmed = tr.warmup_steps
        offset = explored + warmed
        end = tr.total_steps + (explored if tr.budget == "task" else 0)  # the last env step of the run
        remaining = end - offset
        task_log = TrainLog(mlflow_run, exp.get("train_log_every", DEFAULT_EVERY)).writer("sac/task", offset=offset)
        agent.set_logger(sb3_logger(task_log))  # SAC's losses (and psne/*) every experiment.train_log_every steps
        task.attach(agent)
        if remaining < 1:
            raise ConfigError(f"transfer.total_steps={tr.total_steps} is not allowed: exploration ({explored}) "
                              f"and warm-up ({warmed}) steps leave none to train (transfer.budget={tr.budget})")

        # The loop: SB3's learn, evaluated every transfer.eval_every env steps.
        progress = ProgressBar(end, initial=offset, desc="transfer")
        evaluations = EvalCallback(make_env(), every=tr.eval_every, episodes=tr.eval_episodes,
                                   seed=cfg.seed + EVAL_SEED_OFFSET, sink=mlflow_run, offset=offset, total=end,
                                   metric=lambda: build(cfg.env.metric),
                                   on_result=lambda mean: progress.show(eval_return=f"{mean:.1f}"))
        evaluations.init_callback(agent)
        if training is None:
            evaluations.evaluate_now(offset)  # the transferred policy before any task training
            vec_env = agent.get_env()
            assert vec_env is not None  # make_sac built the agent on env
            vec_env.seed(cfg.seed)
        else:
            assert resume is not None  # training is the resumed checkpoint's
            _restore_training(training, agent, task, evaluations, env, resume)
            progress.advance(agent.num_timesteps)
        callbacks = [progress, evaluations, DumpWhenDue(task_log)]
        callbacks += [checkpointing] if checkpointing is not None else []
        try:
            learn(agent, remaining - agent.num_timesteps, callbacks, reset=training is None)
        finally:
            progress.close()

        # End: the returns, the task policy and its figure.
        return _report(cfg, mlflow_run, out_dir, agent, evaluations, videos,
                       explored=explored, warmed=warmed, random_warmup=random_warmup, end=end)


def _exploration(cfg: DictConfig, mlflow_run: Run, out_dir: Path, resume: Resume | None, training: dict | None,
                 videos: Videos | None, device: torch.device) -> tuple[Any, int, int, Any, bool]:
    """The exploration stage's outcome: the exploration agent (None when resumed in the task stage or
    the method has none), its env steps, the warm-up steps already taken, its state normalization
    (None without one) and whether the task agent normalizes states."""
    exp = cfg.experiment
    if training is not None:
        task = training["task"]
        return None, task["explored"], task["warmed"], None, bool(task.get("normalized_states", False))
    if not is_set(cfg.policy):
        return None, 0, 0, None, False
    if exp.explore_run_id:
        source, explored = load_exploration(mlflow_run, exp.explore_run_id, device)
        mlflow_run.set_tag("explore_run_id", exp.explore_run_id)
    else:
        found = explore_continuous_env(cfg, mlflow_run, steps=exp.steps, warmup_steps=exp.warmup_steps,
                                       log_every=exp.log_every, resume=resume)
        save_exploration(found, cfg, mlflow_run, out_dir, videos)
        source, explored = found.policy.agent, found.steps
    stats = state_normalization(source)
    return source, explored, 0, stats, stats is not None


def load_exploration(mlflow_run: Run, run_id: str, device) -> tuple[SAC, int]:
    """The policy of an earlier exploration run (its ``policy.zip``) and its number of env steps;
    the run was checked at start-up (:func:`hx.run.store_checks.check_store_references`)."""
    with tempfile.TemporaryDirectory() as tmp:
        policy = Path(mlflow_run.client.download_artifacts(run_id, "policy.zip", tmp))
        buffer = Path(mlflow_run.client.download_artifacts(run_id, "buffer.npz", tmp))
        agent = load_sac(policy, device=device)
        steps = int(np.load(buffer)["obs"].shape[0])
    return agent, steps


def _task_env(env: gym.Env, cfg: DictConfig, task: Any, settings: SACSettings, device: torch.device) -> gym.Env:
    """The task stage's env: the task agent's wrapper (with its intrinsic reward, if it needs one),
    then the SAC settings' reward scale."""
    reward = None if task.needs_reward is None else \
        build_with(cfg.reward, obs_dim=flat_dim(env.observation_space), device=device)
    env = task.wrap_env(env, reward)
    if settings.reward_scale != 1.0:
        env = gym.wrappers.TransformReward(env, lambda r: settings.reward_scale * float(r))
    return env


def _restore_training(training: dict, agent: Any, task: Any, evaluations: EvalCallback, env: gym.Env,
                      resume: Resume) -> None:
    """A resumed task stage: the agent, the task agent, the evaluations so far and the RNG states."""
    load_agent_state(agent, training["agent"])
    task.set_state(training["task"]["task_agent"])
    done = training["task"]["evaluations"]
    evaluations.steps, evaluations.returns = list(done["steps"]), list(done["returns"])
    set_env_rng_state(env, training["env"])
    resume.restore_rng()


def _report(cfg: DictConfig, mlflow_run: Run, out_dir: Path, agent: Any, evaluations: EvalCallback,
            videos: Videos | None, *, explored: int, warmed: int, random_warmup: int, end: int) -> float:
    """Log the final and best returns, save the task policy and its returns' figure (and video); the final return."""
    from hx.experiments.plots import coverage_figure, save_figure  # matplotlib: here

    tr = cfg.transfer
    returns = evaluations.returns
    mlflow_run.log_metrics({"final_return": returns[-1], "best_return": max(returns)}, step=end)
    files = hx_dir(out_dir)
    files.mkdir(parents=True, exist_ok=True)
    agent.save(files / "task_policy.zip")
    mlflow_run.log_artifact(files / "task_policy.zip")
    title = f"{cfg.method.name} on {cfg.env.name}, warm-up {'on' if tr.warmup else 'off'} (seed {cfg.seed})"
    figure = coverage_figure({"eval return": returns}, title, xlabel="environment steps", x=evaluations.steps,
                             ylabel="return", ylim=None)
    save_figure(figure, files / "returns.png")
    mlflow_run.log_artifact(files / "returns.png")
    if videos is not None:
        videos.record(lambda obs: agent.predict(obs, deterministic=True)[0], "task")
    warm = f"{warmed} warm-up with the exploration policy" if warmed else f"{random_warmup} random warm-up"
    print(f"[hx] {cfg.method.name} transfer on {cfg.env.name}: final return {returns[-1]:.1f}, best "
          f"{max(returns):.1f} after {end} env steps ({explored} exploring, {warm})")
    return returns[-1]
