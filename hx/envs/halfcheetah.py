"""HalfCheetah-v5 with float32 observations, and its coverage metric (docs/methods.md section 4).

gymnasium's HalfCheetah-v5 as is (17 observed values, the x position excluded; the standard
task reward ``forward_reward_weight * x_velocity - 0.1 * ||a||^2``, which the explore loop logs
per episode as the running-task return), except that observations are float32. The cheetah never
terminates; the TimeLimit of the registration (1000 steps) truncates.
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces
from gymnasium.error import DependencyNotInstalled

from hx.envs import MissingDependency, install_hint
from hx.envs.coverage import BinCoverage

try:  # mujoco is optional (hx[mujoco]); this module loads only when the env is made
    from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv
except (ImportError, DependencyNotInstalled) as err:
    raise MissingDependency(install_hint("halfcheetah", "mujoco")) from err

#: Observation index of the root's pitch angle (``rooty``, radians; unbounded: flips wind it up).
PITCH = 1
#: Observation index of the root's forward velocity (``rootx`` velocity, m/s).
VELOCITY = 8
#: Forward velocities binned by :class:`HalfCheetahCoverage` (m/s); outside values clip in.
VELOCITY_RANGE = (-5.0, 15.0)


class HalfCheetahFloat32Env(HalfCheetahEnv):
    """HalfCheetah-v5 (every constructor argument of it accepted) observing float32."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        box = self.observation_space
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=box.shape, dtype=np.float32)

    def _get_obs(self) -> np.ndarray:
        return super()._get_obs().astype(np.float32)


class HalfCheetahCoverage(BinCoverage):
    """Fraction of a ``bins`` x ``bins`` grid over (pitch, forward velocity) visited.

    Pitch ``obs[:, PITCH]`` is wrapped to [-pi, pi) and cut in ``bins`` equal bins (rows,
    ``axes[0]``); the forward velocity ``obs[:, VELOCITY]`` is cut in ``bins`` equal bins of
    ``velocity_range`` (columns), values below or above it counting in the first or last bin.
    Flat index ``i * bins + j``. Beside the coverage, the posture of the recorded observations:
    ``upside_down``, the fraction whose wrapped pitch is beyond a quarter turn (the cheetah on its
    back, a gait SAC can settle in, far slower than running upright), and ``pitch_abs_mean``, the
    mean absolute wrapped pitch in radians (0 for a level torso).

    Args:
        bins: bins per axis (20).
        velocity_range: (low, high) forward velocity in m/s (``VELOCITY_RANGE``).
    """

    name = "pitch_velocity_bins"
    axes = ("pitch", "velocity")
    running = ("steps_seen", "steps_upside_down", "pitch_abs_sum")

    def __init__(self, bins: int = 20, velocity_range: tuple[float, float] = VELOCITY_RANGE) -> None:
        low, high = (float(v) for v in velocity_range)
        if int(bins) < 1:
            raise ValueError(f"bins must be an integer >= 1, got {bins!r}")
        if not high > low:
            raise ValueError(f"velocity_range must be (low, high) with high > low, got {velocity_range!r}")
        self.bins = int(bins)
        self.velocity_range = (low, high)
        self.grid_shape = (self.bins, self.bins)
        self.extent = (-np.pi, np.pi, low, high)
        super().__init__()
        self.steps_seen, self.steps_upside_down, self.pitch_abs_sum = 0, 0, 0.0

    def bin_index(self, obs: np.ndarray) -> np.ndarray:
        pitch = _pitch_from_minus_pi(obs)  # in [0, 2 pi)
        i = np.floor(pitch / (2 * np.pi) * self.bins).astype(np.int64) % self.bins
        low, high = self.velocity_range
        j = np.floor((obs[:, VELOCITY] - low) / (high - low) * self.bins).astype(np.int64)
        return i * self.bins + np.clip(j, 0, self.bins - 1)

    def observe_extra(self, obs: np.ndarray) -> None:
        tilt = np.abs(wrapped_pitch(obs))
        self.steps_seen += len(obs)
        self.steps_upside_down += int((tilt > np.pi / 2).sum())
        self.pitch_abs_sum += float(tilt.sum())

    def extra_values(self) -> dict[str, float]:
        seen = max(self.steps_seen, 1)
        return {"upside_down": self.steps_upside_down / seen, "pitch_abs_mean": self.pitch_abs_sum / seen}


def _pitch_from_minus_pi(obs: np.ndarray) -> np.ndarray:
    """(N, 17) observations -> (N,) the root's pitch measured from -pi, in [0, 2 pi) (flips wound off)."""
    return np.mod(obs[:, PITCH] + np.pi, 2 * np.pi)


def wrapped_pitch(obs: np.ndarray) -> np.ndarray:
    """(N, 17) observations -> (N,) the root's pitch in [-pi, pi) (0: level; +-pi: on its back)."""
    return _pitch_from_minus_pi(obs) - np.pi
