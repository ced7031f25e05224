"""MAX-style exploration policy: an SB3 SAC trained in imagination on the intrinsic reward.

After every refit of the dynamics model and at every real episode start, as MAX's ``act`` does
([max] ``main.py``; docs/fidelity.md lists each option's source):
1. a fresh agent (or the previous one, ``fresh_agent=false``);
2. ``real_updates`` gradient steps on the real buffer, relabelled with the current model's
   intrinsic reward; then the agent's replay is emptied (``reset_replay``), so that what follows
   trains on imagined data only;
3. ``episodes`` imagined episodes of ``n_actors`` parallel actors x ``horizon`` steps, every actor
   starting at the current real state (``start=current``), in sampled models (drawn anew at every
   imagined step, ``resample=step``; the first ``random_episodes`` of a fresh agent act randomly),
   with ``updates_per_episode`` gradient steps after each;
then the real env is stepped with the agent's deterministic action (``deterministic``) until the
next retraining. The agent is MAX's (``agent``, hx.sb3.explore_sac): it reads states normalized
with the model's normalizer as it is at this retraining, and its actor loss and gradients carry
MAX's penalty and clipping.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import torch
from gymnasium import spaces

from hx.core.buffer import TransitionBuffer
from hx.core.rng_state import generator_state, set_generator_state
from hx.models.base import DynamicsModel
from hx.policies.base import ExplorationPolicy
from hx.policies.contracts import ImaginationSACContract
from hx.rewards.base import IntrinsicReward
from hx.rewards.normalization import RewardNorm, discounted_returns
from hx.sb3.explore_sac import AgentTerms, set_state_normalization
from hx.sb3.imagination_env import ImaginationVecEnv
from hx.sb3.logger import TrainLog
from hx.sb3.sac_agent import (
    SAC,
    SACSettings,
    add_transitions,
    make_sac,
    real_replay,
    save_agent,
)
from hx.sb3.sac_state import agent_state, load_agent_state, replay_of

RELABEL_CHUNK = 4096  # transitions scored per batched reward call when relabelling the buffer


class ImaginationSAC(ImaginationSACContract, ExplorationPolicy):
    """The ``sac_imagination`` policy.

    Args:
        observation_space, action_space: the real env's Box spaces.
        model: the dynamics model imagination runs in.
        reward: the intrinsic reward.
        sac: SAC hyper-parameters (:class:`SACSettings` or a mapping of its fields).
        n_actors, horizon, episodes, random_episodes, updates_per_episode, real_updates: the
            schedule above.
        fresh_agent: build a new agent after every refit (MAX) or keep training the last one.
        start: ``"current"`` (MAX): every imagined episode starts all actors at the real state the
            agent acts from next; ``"buffer"``: each actor at a uniformly drawn state of the whole
            exploration buffer.
        reset_replay: empty the agent's replay after the real updates, before imagining (MAX's
            ``agent.reset_replay()``); False keeps the relabelled real transitions in it.
        deterministic: step the real env with the agent's deterministic (mean) action (MAX's
            ``eval=True``); False samples from the stochastic policy.
        resample: ``"step"`` draws a fresh set of models at every imagined step (the authors'
            generator draws new codes at every forward call; a static ensemble is the same set
            every time); ``"retrain"`` draws one set per retraining.
        retrain_each_episode: retrain (a fresh agent, when ``fresh_agent``) at every real episode
            start too, from the reset state (MAX discards its agent at every episode end).
        next_state: ``"sample"`` (MAX): a probabilistic model's imagined next state is drawn from the
            followed member's Gaussian; ``"mean"`` (the authors, whose models are deterministic):
            its mean.
        follow: ``"member"`` (MAX): each imagined actor follows one randomly chosen model; ``"mean"``:
            every actor steps to the mean over the sampled models (a version of the authors' code).
        agent: what MAX's agent adds to SB3's SAC (:class:`AgentTerms` or a mapping of its fields:
            state normalization, actor penalty, gradient clipping); None: MAX's (the defaults).
        real_transitions: ``"all"`` (MAX): the reactive updates sample every real transition;
            ``"whole_rows"``: only the first ``n_actors * (N // n_actors)`` of them, which is what
            fits the imagination replay's rows (the newest N mod n_actors are dropped).
        reward_norm: how the intrinsic reward is scaled before SAC sees it (:class:`RewardNorm` or a
            mapping of its fields): ``kind=none`` (the default) as the reward gives it; ``return_std``
            divided by the running std of each imagined actor's discounted return, kept for the whole
            run (the real relabelled rewards are divided by the same value). None: ``none``.
        seed: seeds the imagination's draws and the action space.
        device: torch device of the agent.
        train_log: where SAC's training diagnostics go (``sac/explore/*``, logged at the end of a
            retraining, step = real env steps); None: nowhere.
    """

    def __init__(self, *, observation_space: spaces.Box, action_space: spaces.Box, model: DynamicsModel,
                 reward: IntrinsicReward, sac: SACSettings | Mapping | None = None, n_actors: int = 128,
                 horizon: int = 50, episodes: int = 50, random_episodes: int = 3, updates_per_episode: int = 50,
                 real_updates: int = 100, fresh_agent: bool = True, start: str = "current", reset_replay: bool = True,
                 deterministic: bool = True, resample: str = "step", retrain_each_episode: bool = True,
                 next_state: str = "sample", follow: str = "member", agent: AgentTerms | Mapping | None = None,
                 real_transitions: str = "all", reward_norm: RewardNorm | Mapping | None = None, seed: int = 0,
                 device: torch.device | str = "cpu", train_log: TrainLog | None = None) -> None:
        if model is None or reward is None:
            raise ValueError("sac_imagination needs a dynamics model and an intrinsic reward "
                             "(pick method=ours|max|disagreement|icm, or policy=sac_reward)")
        self.check_params(
            dict(n_actors=n_actors, horizon=horizon, episodes=episodes, random_episodes=random_episodes,
                 updates_per_episode=updates_per_episode, real_updates=real_updates, start=start, resample=resample,
                 next_state=next_state, follow=follow, real_transitions=real_transitions)
        )
        self.terms = AgentTerms.create(agent)
        self.normalizer = RewardNorm.create(reward_norm).make()  # None: rewards as given
        self.real_transitions = real_transitions
        self.start, self.resample = start, resample
        self.reset_replay, self.deterministic = bool(reset_replay), bool(deterministic)
        self.retrain_each_episode = bool(retrain_each_episode)
        self.model, self.reward = model, reward
        self.settings = SACSettings.create(sac)
        self.n_actors, self.horizon, self.episodes = n_actors, horizon, episodes
        self.random_episodes, self.updates_per_episode = random_episodes, updates_per_episode
        self.real_updates, self.fresh_agent = real_updates, bool(fresh_agent)
        self.device = torch.device(device)
        self.venv = ImaginationVecEnv(observation_space, action_space, n_actors=n_actors, horizon=horizon,
                                      reward_scale=self.settings.reward_scale, next_state=next_state, follow=follow,
                                      seed=seed, normalizer=self.normalizer)
        self.action_space = action_space
        self.agent: SAC | None = None
        self.updates = 0
        self.log = None if train_log is None else train_log.writer("sac/explore")  # one throttle for every agent

    def _new_agent(self):
        per_episode = self.horizon * self.n_actors
        return make_sac(
            self.venv,
            self.settings,
            device=self.device,
            learning_starts=self.random_episodes * per_episode,
            train_freq=(self.horizon, "step"),
            gradient_steps=self.updates_per_episode,
            log=self.log,
            **self.terms.sac_kwargs(),
        )

    @torch.no_grad()
    def relabel(self, obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """(N,) intrinsic rewards of real transitions under the current model, in chunks."""
        models = self.model.sample()
        parts = []
        for i in range(0, obs.shape[0], RELABEL_CHUNK):
            s, a, s2 = obs[i : i + RELABEL_CHUNK], act[i : i + RELABEL_CHUNK], next_obs[i : i + RELABEL_CHUNK]
            parts.append(self.reward(models.predict(s, a), s2))
        return torch.cat(parts)

    def update(self, buffer: TransitionBuffer, state: np.ndarray) -> dict[str, float]:
        """Retrain the agent after a refit of the model (or at an episode start), imagining from
        ``state`` (d,), the real state it acts from next (``start=current``); returns stats."""
        if self.agent is None or self.fresh_agent:
            self.agent = self._new_agent()
        else:
            self.agent.learning_starts = 0  # random actions only for a fresh agent
        if self.terms.normalize_states:  # the model's statistics as this refit left them
            set_state_normalization(self.agent, *self.model.state_statistics())
        obs, act, next_obs = buffer.tensors()
        stats: dict[str, float] = {}
        if self.real_updates > 0 and obs.shape[0] > 0:
            raw = self.relabel(obs, act, next_obs)  # (N,)
            rewards = (raw if self.normalizer is None else raw / self._divisor(raw)) * self.settings.reward_scale
            self._train_on_real(*(t.cpu().numpy() for t in (obs, act, rewards, next_obs)))
            stats["real_reward"] = (float(rewards.mean()) / self.settings.reward_scale if self.normalizer is None
                                    else float(raw.mean()))  # unscaled, unnormalized
        if self.reset_replay:
            replay_of(self.agent).reset()
        starts = (
            obs
            if self.start == "buffer"
            else torch.as_tensor(np.asarray(state), dtype=torch.float32, device=obs.device).reshape(1, -1)
        )
        self.venv.set_models(
            self.model.sample(), self.reward, starts, resample=self.model.sample if self.resample == "step" else None
        )
        self.agent.learn(
            total_timesteps=self.episodes * self.horizon * self.n_actors, reset_num_timesteps=True,
            log_interval=None,  # type: ignore[arg-type]  # None: no episode-count dumps
        )  # SB3 would dump at imagined steps; hx dumps at real ones:
        self.agent.logger.dump(step=len(buffer))  # this retraining's last losses, step = real env steps
        stats["imagined_reward"] = self.venv.mean_reward()
        stats["imagined_nonfinite"] = self.venv.nonfinite_fraction()
        self.updates += 1
        return stats

    def _divisor(self, relabelled: torch.Tensor) -> float:
        """What the relabelled real rewards (N,) are divided by under ``reward_norm=return_std``: the
        running return std, which, before any imagined step, starts from the real buffer read as one
        stream in the order it was collected."""
        assert self.normalizer is not None  # only called with one
        if not self.normalizer.observed:
            self.normalizer.observe_values(discounted_returns(relabelled, self.normalizer.gamma))
        return self.normalizer.divisor()

    def _train_on_real(self, obs: np.ndarray, act: np.ndarray, rewards: np.ndarray, next_obs: np.ndarray) -> None:
        """``real_updates`` gradient steps on the relabelled real transitions (N, ...). With
        ``real_transitions="all"`` they sample a replay of all N (:func:`real_replay`), swapped in
        for these steps; the agent's own replay then gets them too when it is not reset."""
        agent = self.agent
        assert agent is not None  # update built it
        if self.real_transitions == "all":
            own, agent.replay_buffer = (
                agent.replay_buffer,
                real_replay(agent, obs, act, rewards, next_obs),
            )
            try:  # SB3 samples with replacement: any batch size works
                agent.train(gradient_steps=self.real_updates, batch_size=self.settings.batch_size)
            finally:
                agent.replay_buffer = own
            if not self.reset_replay:
                add_transitions(agent, obs, act, rewards, next_obs)
        elif add_transitions(agent, obs, act, rewards, next_obs) > 0:
            agent.train(gradient_steps=self.real_updates, batch_size=self.settings.batch_size)

    def act(self, obs: np.ndarray) -> np.ndarray:
        """The agent's action (deterministic or sampled); uniformly random before the first update."""
        if self.agent is None:
            return self.action_space.sample()
        action, _ = self.agent.predict(obs, deterministic=self.deterministic)
        return action

    def get_state(self) -> dict:
        """The agent (networks, optimizers, replay buffer), the schedule's counter, the draws."""
        return {
            "agent": None if self.agent is None else agent_state(self.agent),
            "updates": self.updates,
            "imagination": generator_state(self.venv.generator),
            "action_space": generator_state(self.action_space.np_random),
            "reward_norm": None if self.normalizer is None else self.normalizer.get_state(),
        }

    def set_state(self, state: dict) -> None:
        self.updates = int(state["updates"])
        self.agent = None
        if state["agent"] is not None:
            agent = self._new_agent()
            load_agent_state(agent, state["agent"])
            self.agent = agent
        set_generator_state(self.venv.generator, state["imagination"])
        set_generator_state(self.action_space.np_random, state["action_space"])
        if self.normalizer is not None and state.get("reward_norm") is not None:
            self.normalizer.set_state(state["reward_norm"])  # a checkpoint of older code has none: fresh

    def save(self, path: Path) -> Path | None:
        """Save the agent as an SB3 zip (loadable with ``stable_baselines3.SAC.load``); None if untrained."""
        return save_agent(self.agent, path)
