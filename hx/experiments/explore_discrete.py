"""Pure exploration on a finite env (the chain, the grid), as the supplement describes it:

at every real step the policy acts (MCTS plans in the table of a freshly sampled ensemble, by
intrinsic reward), the transition is stored, the model is refit; the env's coverage metric is
logged after every episode; the run stops after ``episodes`` or once every transition is tried; the
trained model is logged as ``model.pt`` (hx.models.artifact).
The env is read only through :class:`hx.envs.finite.FiniteEnv`, the policy only through
:class:`hx.policies.finite.FinitePolicy`.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from omegaconf import DictConfig
from tqdm.auto import tqdm

from hx.core.buffer import TransitionBuffer
from hx.core.checkpoint import Resume
from hx.core.config import build, build_with, env_kwargs, is_set
from hx.core.nonfinite import Diverged
from hx.core.paths import hx_dir
from hx.core.rng_state import env_rng_state, set_env_rng_state
from hx.core.utils import flat_dim, resolve_device, seed_everything
from hx.envs.finite import FiniteCoverage, episode_horizon, finite_env, one_hot_actions
from hx.envs.finite import n_actions as n_actions_of
from hx.experiments.contracts import ExploreDiscreteContract
from hx.experiments.recorder import Refits, learners_of
from hx.models.artifact import MODEL_FILE, learner_entries, save_learners
from hx.policies.finite import FinitePolicy
from hx.policies.model_table import all_inputs
from hx.store.tracking import Run


class ExploreDiscrete(ExploreDiscreteContract):
    """``experiment=explore`` on a finite env (``conf/family/discrete.yaml``): counted in episodes,
    it may stop once every transition is tried. The env must be a
    :class:`~hx.envs.finite.FiniteEnv` (its contract's check,
    :class:`hx.experiments.contracts.ExploreDiscreteContract`); its episode length bounds the env steps."""

    @classmethod
    def env_steps(cls, cfg: DictConfig) -> int:
        return int(cfg.experiment.episodes) * finite_horizon(cfg.env)

    @classmethod
    def run(cls, cfg: DictConfig, mlflow_run: Run, out_dir: Path, resume: Resume | None = None) -> float:
        """Build env, model, reward and policy from the config, explore (:func:`explore_finite_env`, below),
        log the results; the headline coverage value."""
        # Setup: the env, the model and reward that learn from the buffer, the policy that plans in them.
        seed_everything(cfg.seed)
        device = resolve_device(cfg.device)
        env = gym.make(cfg.env.id, **env_kwargs(cfg.env))
        finite = finite_env(env)
        obs_dim, n_actions = flat_dim(env.observation_space), n_actions_of(env)

        model = build(cfg.model, obs_dim=obs_dim, act_dim=n_actions, device=device) if is_set(cfg.model) else None
        reward = build(cfg.reward) if is_set(cfg.reward) else None
        observations = torch.as_tensor(finite.observations(), dtype=torch.float32, device=device)  # (S, do)
        policy = build_with(cfg.policy, model=model, reward=reward, observations=observations,
                            action_space=env.action_space)
        if model is not None:  # every (state, action) input: the generator's prior_points=domain reads it
            model.set_input_domain(*all_inputs(observations, one_hot_actions(n_actions, device=device)))
        refits = Refits(TransitionBuffer(obs_dim, n_actions, device=device), learners_of(model, reward))

        # The loop, then what it leaves: the curves, the figures, the trained model (model.pt).
        exp = cfg.experiment
        result = explore_finite_env(env, policy, refits, finite.coverage(), episodes=exp.episodes,
                                    stop_when_complete=exp.stop_when_complete, seed=cfg.seed, mlflow_run=mlflow_run,
                                    resume=resume)
        env.close()
        entries = learner_entries(model, cfg.model, reward, cfg.reward,
                                  model_kwargs={"obs_dim": obs_dim, "act_dim": n_actions},
                                  reward_kwargs={})
        return save_finite_exploration(result, cfg, mlflow_run, out_dir, refits.buffer, entries)


@dataclass
class ExploreResult:
    """Per-episode values of the coverage metric and, when reached, the first complete episode."""

    curves: dict[str, list[float]] = field(default_factory=dict)  # metric name -> one value per episode
    episodes_to_full: int | None = None
    visits: np.ndarray | None = None  # (S, A) times each (state, action) pair was tried


def explore_finite_env(env: gym.Env, policy: FinitePolicy, refits: Refits, coverage: FiniteCoverage, *,
                       episodes: int, stop_when_complete: bool, seed: int, mlflow_run: Run,
                   resume: Resume | None = None) -> ExploreResult:
    """Act, store, refit, log: the exploration loop of a finite env.

    With ``resume``, a checkpoint is saved at the end of an episode when due (and then the loop
    stops if a stop signal came); a resumed loop continues after the checkpoint's episode."""
    finite = finite_env(env)
    horizon = episode_horizon(env)
    buffer = refits.buffer
    actions = one_hot_actions(n_actions_of(env), device=buffer.device)  # (A, A)
    result = ExploreResult()
    step, done = 0, 0

    def state() -> dict:
        return {"episode": episode, "step": step, "refits": refits.get_state(), "coverage": coverage.get_state(),
                "buffer": buffer.get_state(), "policy": policy.get_state(), "env": env_rng_state(env),
                "result": {"curves": result.curves, "episodes_to_full": result.episodes_to_full}}

    if resume is not None and resume.resumed:
        done, step, result = _restore(resume, env, policy, refits, coverage)
    bar = tqdm(total=episodes * horizon, initial=step, unit="step", desc="explore", dynamic_ncols=True,
               mininterval=1.0)
    for episode in range(done + 1, episodes + 1):
        obs, info = env.reset(seed=seed if episode == 1 else None)
        now = finite.state_in(obs, info)
        coverage.reset(now)
        for t in range(horizon):
            action = policy.act(now, steps_left=horizon - t)
            next_obs, _, terminated, truncated, info = env.step(action)
            after = finite.state_in(next_obs, info)
            buffer.add(obs, actions[action], next_obs)
            coverage.update(now, action, after)
            step += 1
            _after_step(refits, step, resume, state)
            obs, now = next_obs, after
            bar.update(1)
            if terminated or truncated:
                break
        _log_episode(episode, result, coverage, refits, mlflow_run, bar)
        if coverage.complete and result.episodes_to_full is None:
            result.episodes_to_full = episode
            if stop_when_complete:
                break
        if resume is not None and episode < episodes:
            resume.checkpoints.at_boundary(step, state)
    bar.close()
    result.visits = coverage.transition_counts.copy()
    return result


def _restore(resume: Resume, env: gym.Env, policy: FinitePolicy, refits: Refits,
             coverage: FiniteCoverage) -> tuple[int, int, ExploreResult]:
    """Set the loop's parts to the checkpoint's state; its last episode, its step and the result so far."""
    saved = resume.saved
    coverage.set_state(saved["coverage"])
    refits.buffer.set_state(saved["buffer"])
    refits.set_state(saved["refits"])
    policy.set_state(saved["policy"])
    result = ExploreResult(**saved["result"])
    env.reset()  # a fresh env must be reset once; the generators below make this the next reset
    set_env_rng_state(env, saved["env"])
    resume.restore_rng()
    return saved["episode"], saved["step"], result


def _after_step(refits: Refits, step: int, resume: Resume | None, state: Callable[[], dict]) -> None:
    """Refit when due; a diverged fit's message names the state saved for it (with ``resume``)."""
    try:
        refits.after_step(step)
    except Diverged as err:
        if resume is not None:
            err.args = (f"{err} (its state: {resume.checkpoints.save_failed(step, state())})",)
        raise


def _log_episode(episode: int, result: ExploreResult, coverage: FiniteCoverage, refits: Refits, mlflow_run: Run,
                 bar: tqdm) -> None:
    """An episode's coverage values into the result's curves, with the learners' losses into MLflow."""
    values = coverage.values()
    for name, value in values.items():
        result.curves.setdefault(name, []).append(value)
    losses = {f"{label}_loss": refits.losses.get(f"{label}_loss", float("nan")) for label in refits.learners}
    mlflow_run.log_metrics({**values, **losses}, step=episode)
    headline, value = next(iter(values.items()))
    bar.set_postfix(dict(sorted({"episode": episode, headline: f"{value:.3f}"}.items())))  # as keywords would


def save_finite_exploration(result: ExploreResult, cfg: DictConfig, mlflow_run: Run, out_dir: Path,
                            buffer: TransitionBuffer, entries: dict) -> float:
    """Log the final values (and the first complete episode), the coverage and visits figures and the
    learners ``entries`` as ``model.pt``; the headline (first) metric's final value."""
    episodes = len(next(iter(result.curves.values())))
    final = {name: curve[-1] for name, curve in result.curves.items()}
    summary = {f"final_{name}": value for name, value in final.items()}
    if result.episodes_to_full is not None:
        summary["episodes_to_full"] = result.episodes_to_full
    mlflow_run.log_metrics(summary, step=episodes)

    curves = {name.replace("_", " "): curve for name, curve in result.curves.items()}
    from hx.experiments.plots import coverage_figure, save_figure, visits_figure  # matplotlib: here

    title = f"{cfg.method.name} on {cfg.env.name} (seed {cfg.seed})"
    figures = {"coverage.png": coverage_figure(curves, title), "visits.png": visits_figure(result.visits, title)}
    for name, figure in figures.items():
        save_figure(figure, hx_dir(out_dir) / name)
        mlflow_run.log_artifact(hx_dir(out_dir) / name)
    model_file = save_learners(hx_dir(out_dir) / MODEL_FILE, entries, buffer.tensors())
    if model_file is not None:
        mlflow_run.log_artifact(model_file)
    full = (f"every transition tried by episode {result.episodes_to_full}" if result.episodes_to_full
            else "not every transition tried")
    shown = ", ".join(f"{name.replace('_', ' ')} {value:.3f}" for name, value in final.items())
    kept = f"; {MODEL_FILE} ({', '.join(entries)}) saved as a run artifact" if model_file else ""
    print(f"[hx] {cfg.method.name} on {cfg.env.name}: {shown} after {episodes} episodes ({full}){kept}")
    return next(iter(final.values()))


def finite_horizon(env_cfg: DictConfig) -> int:
    """Steps per episode of the configured finite env (as the loop reads it from the made env)."""
    env = gym.make(env_cfg.id, **env_kwargs(env_cfg))
    try:
        return episode_horizon(env)
    finally:
        env.close()


