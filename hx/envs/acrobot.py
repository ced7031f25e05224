"""Acrobot with a continuous torque, and its coverage metric (docs/methods.md section 4, [ours]).

Gymnasium's Acrobot-v1 dynamics ("book" equations of Sutton & Barto, RK4 over ``dt = 0.2`` s,
angles wrapped to [-pi, pi), velocities bounded by 4 pi and 9 pi) with the three discrete torques
replaced by one continuous torque in [-1, 1], so that SAC can act in it.
"""
from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.envs.classic_control.acrobot import AcrobotEnv, bound, rk4, wrap

from hx.envs.coverage import BinCoverage

#: Index of cos(theta1), sin(theta1), cos(theta2), sin(theta2) in the observation.
COS1, SIN1, COS2, SIN2 = 0, 1, 2, 3
#: Slice of the angular velocities (dtheta1, dtheta2) in the observation.
VEL_SLICE = slice(4, 6)
#: Tip height above the pivot, in link lengths, at which Acrobot-v1 counts the swing-up done.
GOAL_HEIGHT = 1.0


class ContinuousAcrobotEnv(AcrobotEnv):
    """Acrobot-v1 with ``Box(-1, 1, (1,))`` actions: the torque on the joint is the clipped action.

    Observation (float32, 6): ``[cos t1, sin t1, cos t2, sin t2, dt1, dt2]`` as in Acrobot-v1.
    Reward: Acrobot-v1's, -1 per step while the tip is at or below ``GOAL_HEIGHT`` and 0 above it,
    but reaching the goal does not end the episode: ``terminated`` is always False (pure
    exploration; the TimeLimit of the registration, 500 steps, truncates).
    """

    def __init__(self, render_mode: str | None = None) -> None:
        super().__init__(render_mode=render_mode)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        assert self.state is not None, "Call reset before step."
        torque = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        if self.torque_noise_max > 0:
            torque += self.np_random.uniform(-self.torque_noise_max, self.torque_noise_max)
        ns = rk4(self._dsdt, np.append(self.state, torque), [0, self.dt])
        ns[0] = wrap(ns[0], -np.pi, np.pi)
        ns[1] = wrap(ns[1], -np.pi, np.pi)
        ns[2] = bound(ns[2], -self.MAX_VEL_1, self.MAX_VEL_1)
        ns[3] = bound(ns[3], -self.MAX_VEL_2, self.MAX_VEL_2)
        self.state = ns
        reward = 0.0 if self._terminal() else -1.0
        if self.render_mode == "human":
            self.render()
        return self._get_ob(), reward, False, False, {}


def tip_height(obs: np.ndarray) -> np.ndarray:
    """(N, 6) observations -> (N,) tip height ``-cos t1 - cos(t1 + t2)`` in [-2, 2] link lengths."""
    # cos(t1 + t2) = cos t1 cos t2 - sin t1 sin t2
    return -obs[:, COS1] - (obs[:, COS1] * obs[:, COS2] - obs[:, SIN1] * obs[:, SIN2])


class AcrobotCoverage(BinCoverage):
    """Fraction of a ``bins`` x ``bins`` grid over (theta1, theta2) in [-pi, pi)^2 visited.

    The angles are ``atan2(sin, cos)`` of the observation; bin (i, j) holds theta1 in
    ``[-pi + i w, -pi + (i + 1) w)`` and theta2 likewise, ``w = 2 pi / bins``; the flat index is
    ``i * bins + j`` (theta1 = rows, ``axes[0]``). theta = pi falls in bin 0 (it is -pi).
    Extra value ``max_tip_height``: the highest :func:`tip_height` seen (-inf before any update).

    Args:
        bins: bins per angle (20 in docs/methods.md section 4).
    """

    name = "angle_bins"
    running = ("max_tip_height",)
    axes = ("theta1", "theta2")
    extent = (-np.pi, np.pi, -np.pi, np.pi)

    def __init__(self, bins: int = 20) -> None:
        if int(bins) < 1:
            raise ValueError(f"bins must be an integer >= 1, got {bins!r}")
        self.bins = int(bins)
        self.grid_shape = (self.bins, self.bins)
        super().__init__()
        self.max_tip_height = -np.inf

    def angle_bin(self, theta: np.ndarray) -> np.ndarray:
        """(N,) angles in radians -> (N,) bins in [0, bins) of the circle from -pi."""
        return np.floor((theta + np.pi) / (2 * np.pi) * self.bins).astype(np.int64) % self.bins

    def bin_index(self, obs: np.ndarray) -> np.ndarray:
        i = self.angle_bin(np.arctan2(obs[:, SIN1], obs[:, COS1]))
        j = self.angle_bin(np.arctan2(obs[:, SIN2], obs[:, COS2]))
        return i * self.bins + j

    def observe_extra(self, obs: np.ndarray) -> None:
        if len(obs):
            self.max_tip_height = max(self.max_tip_height, float(tip_height(obs).max()))

    def extra_values(self) -> dict[str, float]:
        return {"max_tip_height": float(self.max_tip_height)}
