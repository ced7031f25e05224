"""Videos of a policy's episodes (``experiment.video``), logged as MLflow artifacts under ``video/``.

One episode of the final exploration policy (``video/explore-episode-0.mp4``) and, in a transfer,
one of the trained task policy acting deterministically (``video/task-episode-0.mp4``), each in a
fresh env made with ``render_mode="rgb_array"`` and recorded by gymnasium's ``RecordVideo``
(which encodes with moviepy). Rendering is offscreen (:func:`offscreen`): MuJoCo with ``MUJOCO_GL=egl``,
pygame (Acrobot) with SDL's dummy video driver, each set only when unset. Each video saved is
said in one line with its path and its artifact.

Frames are drawn without MuJoCo's shadows and multisampling: on a machine without a GPU (EGL on
Mesa's software renderer) a 480x480 frame with the default 4096-pixel shadow map takes about
0.4 s, without about 20-50 ms. The chain cannot render images, so ``experiment.video=true``
is refused on it at start-up (:meth:`Videos.check_env`).

Recording draws no number from the run's generators (torch's, numpy's and Python's are put back
afterwards), so a run's metrics are the same with and without videos.
"""
from __future__ import annotations

import os
import random
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from omegaconf import DictConfig

from hx.core.config import env_kwargs
from hx.core.env_tree import envs_within
from hx.core.paths import hx_dir
from hx.experiments.contracts import MOVIEPY_HINT, VideosContract
from hx.store.tracking import Run

VIDEO_SEED_OFFSET = 20_000  # the recorded episodes reset with seed + 20000


def offscreen() -> None:
    """Render without a display: MuJoCo through EGL (``MUJOCO_GL=egl``) and pygame, which draws the
    classic-control envs, to SDL's dummy video driver (``SDL_VIDEODRIVER=dummy``), whose default probing
    of X11 / Wayland prints "error: XDG_RUNTIME_DIR is invalid or not set" at every ``pygame.init()``
    on a machine without a desktop session. A value already set is kept (MUJOCO_GL=osmesa, a display)."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


class Videos(VideosContract):
    """Records one episode of a policy per call of :meth:`record` and logs it under ``video/``.

    Args:
        make_env: ``make_env(render_mode=...)``, a fresh env of the run's kind.
        video_length: frames per video at most (0: the whole episode).
        folder: where the files are written (``<output dir>/hx/video``).
        mlflow_run: the job's MLflow run.
        seed: the run's seed (episodes reset with ``seed + 20000``).
    """

    def __init__(
        self, make_env: Callable[..., gym.Env], *, video_length: int, folder: Path, mlflow_run: Run, seed: int
    ) -> None:
        self.check_params({"video_length": video_length})
        self.make_env, self.video_length = make_env, int(video_length)
        self.folder, self.mlflow_run, self.seed = Path(folder), mlflow_run, int(seed)
        offscreen()

    def _env(self) -> gym.Env:
        env = self.make_env(render_mode="rgb_array")
        for model in _mujoco_models(env):  # before the first render, which builds the GL context
            model.vis.quality.shadowsize, model.vis.quality.offsamples = 0, 0
        return env

    def probe(self) -> None:
        """Render one frame now, so that a machine that cannot render fails before any compute."""
        try:
            import moviepy  # noqa: F401
        except ImportError:
            raise RuntimeError(f"experiment.video=true needs moviepy: {MOVIEPY_HINT}") from None
        env = self._env()
        try:
            env.reset(seed=self.seed + VIDEO_SEED_OFFSET)
            frame = env.render()
        except Exception as err:
            raise RuntimeError(
                f"experiment.video=true, but this env cannot render here ({type(err).__name__}: "
                f"{err}); MuJoCo renders offscreen with MUJOCO_GL=egl (or osmesa)"
            ) from err
        finally:
            env.close()
        if not isinstance(frame, np.ndarray) or frame.ndim != 3:
            raise RuntimeError(
                f"experiment.video=true, but the env's render() gave {type(frame).__name__}, not an (H, W, 3) image"
            )

    def record(self, act: Callable[[np.ndarray], np.ndarray], name: str) -> Path:
        """One episode of ``act(obs) -> action`` as ``video/<name>-episode-0.mp4``; the file written."""
        folder = self.folder / name
        env = gym.wrappers.RecordVideo(
            self._env(), str(folder), episode_trigger=lambda episode: episode == 0, name_prefix=name
        )
        state = torch.random.get_rng_state(), np.random.get_state(), random.getstate()
        try:
            obs, _ = env.reset(seed=self.seed + VIDEO_SEED_OFFSET)
            frames, done = 1, False  # the reset's frame, then one per step; close() writes the file
            while not done and (self.video_length == 0 or frames < self.video_length):
                obs, _, terminated, truncated, _ = env.step(act(obs))
                frames, done = frames + 1, terminated or truncated
        finally:
            env.close()  # writes the file
            torch.random.set_rng_state(state[0])
            np.random.set_state(state[1])
            random.setstate(state[2])
        path = folder / f"{name}-episode-0.mp4"
        if not path.is_file():
            raise RuntimeError(f"RecordVideo wrote no {path}")
        self.mlflow_run.log_artifact(path, "video")
        print(
            f"[hx] video of the {name} policy ({frames} frames) saved to {path}, logged as run artifact "
            f"video/{path.name}"
        )
        return path


def _mujoco_models(env: gym.Env) -> list:
    """The MuJoCo models of ``env`` and of the envs it holds (an inner maze or hand env)."""
    return [e.model for e in envs_within(env) if type(getattr(e, "model", None)).__name__ == "MjModel"]


def videos_for(cfg: DictConfig, mlflow_run: Run, out_dir: Path) -> Videos | None:
    """The run's :class:`Videos` when ``experiment.video`` is on (checked to render now), else None."""
    if not cfg.experiment.get("video", False):
        return None
    kwargs = env_kwargs(cfg.env)
    videos = Videos(
        lambda **extra: gym.make(cfg.env.id, **kwargs, **extra),
        video_length=int(cfg.experiment.get("video_length", 0)),
        folder=hx_dir(out_dir) / "video",
        mlflow_run=mlflow_run,
        seed=int(cfg.seed),
    )
    videos.probe()
    return videos
