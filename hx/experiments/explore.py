"""Pure exploration on a discrete env (the chain), as the supplement describes it:

at every real step sample a fresh ensemble from the model, plan with MCTS in the sampled models
by intrinsic reward, act in the real env, store the transition, refit the model; log coverage
after every episode; stop after `episodes` or once every transition has been tried.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from omegaconf import DictConfig
from tqdm.auto import tqdm

import hx.envs  # noqa: F401  (registers hx/ envs)
from hx.buffer import TransitionBuffer
from hx.divergence import Diverged, check_loss
from hx.rng_state import env_rng_state, set_env_rng_state
from hx.config import build, env_kwargs, is_set
from hx.envs.coverage import ChainCoverage
from hx.experiments.plots import coverage_figure, save_figure, visits_figure
from hx.policies.model_table import all_inputs, tabulate
from hx.resume import Resume, restore_rng
from hx.tracking import Run
from hx.utils import resolve_device, seed_everything
from hx.job import hx_dir
from hx.experiments.base import Steps
from hx.params import Flag, Int, refuse


@dataclass
class ExploreResult:
    """Per-episode coverage and, when reached, the first episode with every transition tried."""

    transitions_explored: list[float] = field(default_factory=list)
    states_visited: list[float] = field(default_factory=list)
    episodes_to_full: int | None = None
    visits: np.ndarray | None = None  # (N, A) times each (state, action) pair was tried


class Planner:
    """Chooses real actions: MCTS in a freshly sampled ensemble, or uniformly random without a model."""

    def __init__(self, policy, model, reward, observations: torch.Tensor, n_actions: int) -> None:
        self.policy, self.model, self.reward = policy, model, reward
        self.observations = observations  # (S, do): every observation the env can emit
        self.action_vectors = torch.eye(n_actions, device=observations.device)  # (A, A) one-hot

    def act(self, state: int, steps_left: int) -> int:
        table = None
        if self.model is not None:
            with torch.no_grad():
                table = tabulate(self.model.sample(), self.observations, self.action_vectors, self.reward)
        return int(self.policy.act(table, state, steps_left))


def explore_discrete(
    env: gym.Env,
    planner: Planner,
    model,
    *,
    episodes: int,
    stop_when_complete: bool,
    seed: int,
    log: Run,
    resume: Resume | None = None,
) -> ExploreResult:
    """Act, store, refit, log: the exploration loop for a finite-state env.

    With ``resume``, a checkpoint is saved at the end of an episode when due (and then the loop
    stops if a stop signal came); a resumed loop continues after the checkpoint's episode."""
    chain = env.unwrapped
    horizon = env.spec.max_episode_steps or chain.episode_length
    n_actions = env.action_space.n
    coverage = ChainCoverage(chain.n_states, n_actions)
    buffer = TransitionBuffer(env.observation_space.shape[0], n_actions, device=planner.observations.device)
    result = ExploreResult()
    step, loss, done = 0, float("nan"), 0

    def state() -> dict:
        return {"episode": episode, "step": step, "loss": loss, "coverage": coverage.get_state(),
                "buffer": buffer.get_state(), "model": None if model is None else model.get_state(),
                "policy": planner.policy.get_state(), "env": env_rng_state(env),
                "result": {"transitions_explored": result.transitions_explored,
                           "states_visited": result.states_visited, "episodes_to_full": result.episodes_to_full}}

    if resume is not None and resume.resumed:
        saved = resume.state
        done, step, loss = saved["episode"], saved["step"], saved["loss"]
        coverage.set_state(saved["coverage"])
        buffer.set_state(saved["buffer"])
        if model is not None:
            model.set_state(saved["model"])
        planner.policy.set_state(saved["policy"])
        result = ExploreResult(**saved["result"])
        env.reset()  # a fresh env must be reset once; the generators below make this the next reset
        set_env_rng_state(env, saved["env"])
        restore_rng(resume)
    bar = tqdm(total=episodes * horizon, initial=step, unit="step", desc="explore", dynamic_ncols=True,
               mininterval=1.0)
    for episode in range(done + 1, episodes + 1):
        obs, info = env.reset(seed=seed if episode == 1 else None)
        coverage.reset(info["state"])
        for t in range(horizon):
            state_id = info["state"]
            action = planner.act(state_id, steps_left=horizon - t)
            next_obs, _, terminated, truncated, info = env.step(action)
            buffer.add(obs, planner.action_vectors[action], next_obs)
            coverage.update(state_id, action, info["state"])
            step += 1
            if model is not None and step % model.fit_every == 0:
                try:
                    loss = check_loss(model.fit(*buffer.tensors())["loss"], type(model).__name__, step)
                except Diverged as err:
                    if resume is not None:
                        err.args = (f"{err} (its state: {resume.checkpoints.save_failed(step, state())})",)
                    raise
            obs = next_obs
            bar.update(1)
            if terminated or truncated:
                break
        result.transitions_explored.append(coverage.transitions_explored)
        result.states_visited.append(coverage.states_visited)
        metrics = {"transitions_explored": coverage.transitions_explored, "states_visited": coverage.states_visited}
        if model is not None:
            metrics["model_loss"] = loss
        log.log_metrics(metrics, step=episode)
        bar.set_postfix(episode=episode, transitions=f"{coverage.transitions_explored:.3f}")
        if coverage.complete and result.episodes_to_full is None:
            result.episodes_to_full = episode
            if stop_when_complete:
                break
        if resume is not None and episode < episodes:
            resume.checkpoints.at_boundary(step, state)
    bar.close()
    result.visits = coverage.transition_counts.copy()
    return result


def run(cfg: DictConfig, log: Run, out_dir: Path, resume: Resume | None = None) -> float:
    """Build env, model, reward and policy from the config, explore, log the results."""
    seed_everything(cfg.seed)
    device = resolve_device(cfg.device)
    env = gym.make(cfg.env.id, **env_kwargs(cfg.env))
    obs_dim, n_actions = int(env.observation_space.shape[0]), int(env.action_space.n)

    model = build(cfg.model, obs_dim=obs_dim, act_dim=n_actions, device=device) if is_set(cfg.model) else None
    reward = build(cfg.reward) if is_set(cfg.reward) else None
    policy = build(cfg.policy) if model is not None else build(cfg.policy, action_space=n_actions)
    observations = torch.as_tensor(env.unwrapped.observations(), dtype=torch.float32, device=device)
    planner = Planner(policy, model, reward, observations, n_actions)
    if model is not None:  # every (state, action) input: the generator's prior_points=domain reads it
        model.set_input_domain(*all_inputs(observations, planner.action_vectors))

    result = explore_discrete(
        env,
        planner,
        model,
        episodes=cfg.experiment.episodes,
        stop_when_complete=cfg.experiment.stop_when_complete,
        seed=cfg.seed,
        log=log,
        resume=resume,
    )
    final = result.transitions_explored[-1]
    summary = {"final_transitions_explored": final, "final_states_visited": result.states_visited[-1]}
    if result.episodes_to_full is not None:
        summary["episodes_to_full"] = result.episodes_to_full
    log.log_metrics(summary, step=len(result.transitions_explored))

    curves = {"transitions explored": result.transitions_explored, "states visited": result.states_visited}
    title = f"{cfg.method.name} on {cfg.env.name} (seed {cfg.seed})"
    figures = {"coverage.png": coverage_figure(curves, title), "visits.png": visits_figure(result.visits, title)}
    for name, figure in figures.items():
        save_figure(figure, hx_dir(out_dir) / name)
        log.log_artifact(hx_dir(out_dir) / name)
    full = f"every transition tried by episode {result.episodes_to_full}" if result.episodes_to_full else "not every transition tried"
    print(
        f"[hx] {cfg.method.name} on {cfg.env.name}: transitions explored {final:.3f}, states visited "
        f"{result.states_visited[-1]:.3f} after {len(result.transitions_explored)} episodes ({full})"
    )
    return final


class Explore(Steps):
    """``experiment=explore``: pure exploration. Discrete envs (the chain) count episodes and may
    stop once every transition is tried (:func:`run`); continuous envs count env steps
    (:mod:`hx.experiments.explore_continuous`)."""

    PARAMS = {"episodes": Int(1), "stop_when_complete": Flag()}

    @classmethod
    def check(cls, cfg: DictConfig) -> None:
        super().check(cfg)
        if not is_set(cfg.policy):
            policy = cfg.policy.get("name")
            refuse("policy", policy, f"experiment=explore needs an exploration policy, and policy={policy} has "
                                     "none (method=sac, psne and rnd_bonus are baselines of experiment=transfer); "
                                     "pick an exploration policy or experiment=transfer")
        if cfg.env.family != "discrete":
            cls.check_steps(cfg)

    @classmethod
    def env_steps(cls, cfg: DictConfig) -> int:
        if cfg.env.family == "discrete":
            horizon = cfg.env.get("episode_length") or cfg.env.n_states + 9
            return int(cfg.experiment.episodes) * int(horizon)
        return int(cfg.experiment.steps)

    @classmethod
    def run(cls, cfg: DictConfig, log: Run, out_dir: Path, resume: Resume | None = None) -> float:
        if cfg.env.family == "discrete":
            return run(cfg, log, out_dir, resume)
        from hx.experiments import explore_continuous

        return explore_continuous.run(cfg, log, out_dir, resume)
