"""The continuous explore loop's schedule (hx.experiments.recorder): when the policy is retrained,
and from which real state - MAX's: after every refit from the state it acts from next, and at every
episode start from the reset state."""
from __future__ import annotations

import numpy as np
import pytest

from hx.core.buffer import TransitionBuffer
from hx.envs.antmaze import AntMazeCoverage
from hx.experiments.recorder import Recorder

OBS = 29


class Learner:
    fit_every = 5

    def fit(self, obs, act, next_obs):
        return {"loss": 0.0}

    def get_state(self):
        return {}

    def set_state(self, state):
        pass


class FakeRun:
    def log_metrics(self, metrics, step):
        pass


def drive(episode_length: int, steps: int, retrain_each_episode: bool, warmup: int = 3):
    """Feed ``steps`` transitions (state k has every value equal to k) in episodes of
    ``episode_length``, a reset after each (state -1000 - episode). Returns the retraining calls as
    (env steps done, state value)."""
    calls = []
    buffer = TransitionBuffer(OBS, 1, capacity=steps)
    rec = Recorder(buffer, AntMazeCoverage(), {"model": Learner()},
                   on_refit=lambda buf, state: calls.append((rec.step, float(state[0]))) or {},
                   warmup_steps=warmup, log_every=1000, total_steps=steps, mlflow_run=FakeRun(),
                   retrain_each_episode=retrain_each_episode)
    obs = np.full(OBS, -1000.0)
    rec.on_reset(obs)
    for t in range(1, steps + 1):
        over = t % episode_length == 0
        next_obs = np.full(OBS, float(t))
        rec.on_step(obs, np.zeros(1), next_obs, 0.0, over)
        obs = next_obs
        if over:
            obs = np.full(OBS, -1000.0 - t // episode_length)
            rec.on_reset(obs)
    rec.close()
    return calls


def test_retrained_after_each_refit_from_the_next_state_and_at_each_episode_start():
    # refits at steps 3, 8, 13, 18; episodes end at 7 and 14; the run at 20 (its last reset: nothing)
    calls = drive(episode_length=7, steps=20, retrain_each_episode=True)
    assert calls == [(3, 3.0), (7, -1001.0), (8, 8.0), (13, 13.0), (14, -1002.0), (18, 18.0)]


def test_a_refit_that_ends_an_episode_retrains_once_from_the_reset_state():
    # episodes of 8: the refit at step 8 ends the first episode, so the policy trains from the reset
    calls = drive(episode_length=8, steps=16, retrain_each_episode=True)
    assert calls == [(3, 3.0), (8, -1001.0), (13, 13.0)]
    assert drive(episode_length=8, steps=16, retrain_each_episode=False) == [(3, 3.0), (8, -1001.0), (13, 13.0)]


def test_without_episode_retraining_only_refits_retrain():
    assert drive(episode_length=7, steps=20, retrain_each_episode=False) == [(3, 3.0), (8, 8.0), (13, 13.0), (18, 18.0)]


def test_no_retraining_before_the_first_refit():
    # episode starts at steps 2 and 4 come before the first refit (step 5); the reset after the
    # run's last step (6) retrains nothing
    assert drive(episode_length=2, steps=6, retrain_each_episode=True, warmup=5) == [(5, 5.0)]
    assert drive(episode_length=2, steps=7, retrain_each_episode=True, warmup=5) == [(5, 5.0), (6, -1003.0)]


@pytest.mark.parametrize("pending", [True, False])
def test_a_pending_retraining_survives_a_checkpoint(pending):
    buffer = TransitionBuffer(OBS, 1, capacity=4)
    args = dict(warmup_steps=1, log_every=1000, total_steps=4, mlflow_run=FakeRun())
    rec = Recorder(buffer, AntMazeCoverage(), {"model": Learner()}, on_refit=None, **args)
    rec.pending, rec.refitting.refits = pending, 2
    state = rec.get_state()
    rec.close()
    calls = []
    again = Recorder(TransitionBuffer(OBS, 1, capacity=4), AntMazeCoverage(), {"model": Learner()},
                     on_refit=lambda buf, s: calls.append(float(s[0])), **args)
    again.set_state(state)
    again.on_reset(np.full(OBS, 7.0))
    again.close()
    assert again.refitting.refits == 2 and calls == ([7.0] if pending else [])
