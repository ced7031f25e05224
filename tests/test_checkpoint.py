"""Checkpoint files: atomic, weights-only, the previous one used when the newest is corrupt; the
signal hand-off to submitit; component states that round-trip."""
from __future__ import annotations

import os
import random
import signal
import time

import numpy as np
import pytest
import torch

from hx.core import checkpoint as ck
from hx.core import rng_state
from hx.core.checkpoint import Checkpoints, Preempted


def _state(x: float) -> dict:
    return {"w": torch.full((3,), x), "counts": np.arange(4, dtype=np.int64),
            "rng": np.random.default_rng(1).bit_generator.state, "legacy": np.random.get_state(),
            "nested": [1, (2.5, "a")]}


def test_save_is_weights_only_and_keeps_the_newest(tmp_path):
    store = Checkpoints(tmp_path, every=10, keep=2)
    for step in (10, 20, 30):
        store.save(step, _state(step))
    assert [p.name for p in store.files()] == ["step-20.pt", "step-30.pt"]
    torch.load(tmp_path / "step-30.pt", weights_only=True)  # nothing in it needs pickle's code paths
    step, state = store.load_latest()
    assert step == 30 and torch.equal(state["w"], torch.full((3,), 30.0))
    assert state["counts"].dtype == np.int64 and state["counts"].tolist() == [0, 1, 2, 3]
    np.random.set_state(state["legacy"])  # numpy's legacy state comes back usable
    assert state["nested"] == [1, (2.5, "a")]
    assert not list(tmp_path.glob("*.tmp"))


def test_a_corrupt_newest_checkpoint_is_reported_and_the_previous_one_used(tmp_path, capsys):
    store = Checkpoints(tmp_path, every=10, keep=3)
    store.save(10, _state(1.0))
    store.save(20, _state(2.0))
    (tmp_path / "step-20.pt").write_bytes(b"not a checkpoint")  # e.g. a disk that filled up
    (tmp_path / ".step-30.abc.tmp").write_bytes(b"partial")  # a write that never got renamed
    again = Checkpoints(tmp_path, every=10)
    step, state = again.load_latest()
    assert step == 10 and float(state["w"][0]) == 1.0
    assert [p.name for p, _ in again.rejected] == ["step-20.pt"]
    assert "step-20.pt is unusable" in capsys.readouterr().err
    assert again.last_saved == 10


def test_no_usable_checkpoint_means_none(tmp_path):
    (tmp_path / "step-5.pt").write_bytes(b"junk")
    store = Checkpoints(tmp_path, every=1)
    assert store.load_latest() is None and len(store.rejected) == 1
    assert Checkpoints(tmp_path / "missing", every=1).load_latest() is None


def test_due_counts_env_steps_since_the_last_save(tmp_path):
    store = Checkpoints(tmp_path, every=100)
    assert not store.due(99) and store.due(100)
    store.save(140, {})
    assert not store.due(200) and store.due(240)
    assert not Checkpoints(tmp_path, every=0).due(10**9)  # 0: only on a signal


def test_a_stop_signal_saves_at_the_next_boundary_then_raises_preempted(tmp_path):
    store = Checkpoints(tmp_path, every=0)
    store.header = {"run_id": "abc"}
    store.install_signal_handlers()
    try:
        os.kill(os.getpid(), signal.SIGUSR1)
        with pytest.raises(Preempted) as err:
            store.at_boundary(7, lambda: {"x": 1})
        assert err.value.step == 7 and err.value.signum == signal.SIGUSR1
        step, state = store.load_latest()
        assert step == 7 and state["run_id"] == "abc" and state["experiment"] == {"x": 1}
        assert set(state["rng"]) >= {"python", "numpy", "torch"}
    finally:
        signal.signal(signal.SIGUSR1, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def test_submitits_signal_is_handed_on_after_the_checkpoint(tmp_path):
    calls = []
    store = Checkpoints(tmp_path, every=0)
    store.hand_off_to(signal.SIGUSR2, lambda signum, frame: calls.append(signum))
    try:
        os.kill(os.getpid(), signal.SIGUSR2)
        assert calls == []  # nothing handed on before the loop saved
        with pytest.raises(Preempted):  # the fake requeue handler returns instead of exiting
            store.at_boundary(3, dict)
        assert calls == [signal.SIGUSR2]
        assert [p.name for p in store.files()] == ["step-3.pt"]
    finally:
        signal.signal(signal.SIGUSR2, signal.SIG_DFL)


def test_submitits_signal_is_handed_on_anyway_when_no_boundary_comes(tmp_path, monkeypatch):
    monkeypatch.setattr(ck, "HANDOFF_S", 1)
    calls = []
    store = Checkpoints(tmp_path, every=0)
    store.hand_off_to(signal.SIGUSR2, lambda signum, frame: calls.append(signum))
    try:
        os.kill(os.getpid(), signal.SIGUSR2)
        deadline = time.time() + 10
        while not calls and time.time() < deadline:
            time.sleep(0.05)
        assert calls == [signal.SIGUSR2] and store.files() == []
    finally:
        signal.signal(signal.SIGUSR2, signal.SIG_DFL)
        signal.signal(signal.SIGALRM, signal.SIG_DFL)


def test_global_generators_round_trip_through_a_checkpoint(tmp_path):
    store = Checkpoints(tmp_path, every=1)
    store.save(1, {"rng": rng_state.global_rng_state()})
    expected = (random.random(), float(np.random.rand()), float(torch.rand(())))
    _, state = store.load_latest()
    rng_state.set_global_rng_state(state["rng"])
    assert (random.random(), float(np.random.rand()), float(torch.rand(()))) == expected


def test_model_state_round_trips(tmp_path):
    from hx.models.ensemble import Ensemble

    def model():
        return Ensemble(obs_dim=3, act_dim=1, ensemble_size=2, hidden_sizes=[8], fit={"steps": 3, "batch_size": 4})

    torch.manual_seed(0)
    data = (torch.randn(20, 3), torch.randn(20, 1), torch.randn(20, 3))
    a = model()
    a.fit(*data)
    store = Checkpoints(tmp_path, every=1)
    store.save(1, {"model": a.get_state(), "rng": rng_state.global_rng_state()})
    loss_a = a.fit(*data)["loss"]
    b = model()
    _, state = store.load_latest()
    b.set_state(state["model"])
    rng_state.set_global_rng_state(state["rng"])
    assert b.fit(*data)["loss"] == loss_a  # same weights, Adam moments and minibatch streams
