"""An exploration run's trained networks as one file, ``model.pt``, that rebuilds them.

What learns from the exploration buffer (hx.experiments.recorder.learners_of: the dynamics model or
the generator, and a reward with networks of its own, RND) is saved at the end of every exploration
run and logged as the run's ``model.pt`` artifact. The file is a ``torch.save`` of::

    {"format": 1,
     "learners": {label: {"group": "model" | "reward",       # the config group it was built from
                          "config": {...},                    # that node, resolved (cfg.model / cfg.reward)
                          "kwargs": {"obs_dim": 6, ...},      # the run-time arguments it was built with
                          "state_dict": {...}}},              # weights and normalizers, on the CPU
     "probe": {"obs": (B, d), "act": (B, a), "next_obs": (B, d),       # B transitions of the run's buffer
               "outputs": {label: tensor}}}                   # what the final networks gave on them

:func:`load_learners` rebuilds each learner from its config node and arguments (as the run did,
``hx.core.config.build_with``), loads its weights and checks that it gives the saved ``outputs`` on the
probe: a file that loads back predicts what the run's final model predicted. ``outputs`` are
:func:`predict`'s: a dynamics model's sampled next states under ``torch.manual_seed(0)`` (the
generator draws its models' codes), RND's novelty of ``next_obs``.
"""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

FORMAT = 1
MODEL_FILE = "model.pt"
PROBE_SIZE = 16  # transitions of the buffer kept in the file to check a reload against
PROBE_SEED = 0


def predict(learner: Any, obs: torch.Tensor, act: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
    """What a learner gives on a batch, reproducibly: a dynamics model's (m, B, d) sampled next states
    (``sample()`` under a fixed torch seed, the global generator put back afterwards), a learning
    reward's (B,) value of ``next_obs``."""
    with torch.no_grad(), torch.random.fork_rng(devices=[]):
        torch.manual_seed(PROBE_SEED)
        if hasattr(learner, "sample"):  # a DynamicsModel
            return learner.sample().predict(obs, act).next_obs.detach().cpu()
        return learner(next_obs=next_obs).detach().cpu()


def save_learners(path: Path, entries: Mapping[str, tuple[Any, str, DictConfig, dict]],
                  probe: tuple[torch.Tensor, torch.Tensor, torch.Tensor]) -> Path | None:
    """Write ``model.pt`` (see the module docstring); None (and no file) when there is nothing to save.

    Args:
        path: the file to write.
        entries: label -> ``(module, group, config node, run-time kwargs)``, e.g.
            ``{"model": (model, "model", cfg.model, {"obs_dim": 6, "act_dim": 1})}``.
        probe: ``(obs, act, next_obs)`` of the buffer, (N, ...) each; the first :data:`PROBE_SIZE` are kept.
    """
    if not entries:
        return None
    obs, act, next_obs = (t[:PROBE_SIZE].detach() for t in probe)
    learners, outputs = {}, {}
    for label, (module, group, node, kwargs) in entries.items():
        config = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)
        learners[label] = {"group": group, "config": config, "kwargs": dict(kwargs),
                           "state_dict": {k: v.detach().cpu() for k, v in module.state_dict().items()}}
        outputs[label] = predict(module, obs, act, next_obs)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"format": FORMAT, "learners": learners,
                "probe": {"obs": obs.cpu(), "act": act.cpu(), "next_obs": next_obs.cpu(), "outputs": outputs}}, path)
    return path


class ModelFileError(ValueError):
    """A ``model.pt`` that cannot be read, rebuilt, or does not predict what it saved."""


def load_learners(path: str | Path, device: str = "cpu", check: bool = True) -> dict[str, Any]:
    """The learners of a ``model.pt`` (label -> module, in eval mode, on ``device``), rebuilt from their
    config nodes; with ``check``, each must give the file's saved outputs on its probe (to float
    tolerance, exactly on the device it was saved from)."""
    from hx.core.config import build_with

    data = torch.load(Path(path), map_location="cpu", weights_only=False)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not a model.pt of format {FORMAT} (hx.models.artifact)")
    probe = data["probe"]
    loaded = {}
    for label, entry in data["learners"].items():
        module = build_with(OmegaConf.create(entry["config"]), **entry["kwargs"], device=device)
        module.load_state_dict(entry["state_dict"])
        module.eval()
        if check:
            got = predict(module, probe["obs"], probe["act"], probe["next_obs"])
            want = probe["outputs"][label]
            if got.shape != want.shape or not torch.allclose(got, want, rtol=1e-5, atol=1e-6):
                raise ModelFileError(f"{path}: the rebuilt {label} does not predict what the run's saved")
        loaded[label] = module
    return loaded


def learner_entries(model: Any, model_node: DictConfig, reward: Any, reward_node: DictConfig, *,
                    model_kwargs: dict, reward_kwargs: dict) -> dict[str, tuple[Any, str, DictConfig, dict]]:
    """:func:`save_learners`'s entries for a run's model (if any) and a reward that learns (under its
    ``label``), the same learners as hx.experiments.recorder.learners_of, with the config nodes
    (``cfg.model``, ``cfg.reward``) and run-time arguments they were built from."""
    entries = {}
    if model is not None:
        entries["model"] = (model, "model", model_node, model_kwargs)
    if reward is not None and getattr(reward, "learns", False):
        entries[reward.label] = (reward, "reward", reward_node, reward_kwargs)
    return entries
