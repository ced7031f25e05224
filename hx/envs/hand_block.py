"""The Shadow hand with a block, goal removed, no reward (docs/methods.md section 4, [authors]).

Built on gymnasium-robotics' ``HandManipulateBlock-v1`` env class (``MujocoHandBlockEnv``,
target position random, target rotation xyz; imported only in the constructor; without the
package it raises :class:`hx.envs.MissingDependency`). It runs on mujoco 3.11.0, not on >= 3.12.
"""
from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from hx.envs import import_robotics
from hx.envs.coverage import BinCoverage

#: The 61-value observation: robot joint angles (24), joint velocities (24), block velocity
#: (6: linear, angular), block position (3) and block quaternion (4: w, x, y, z as MuJoCo's
#: free joint stores it) -- the last 7 are the dict's ``achieved_goal``.
OBS_DIM = 61
BLOCK_POS_SLICE = slice(54, 57)
QUAT_SLICE = slice(57, 61)


class HandBlockExploreEnv(gymnasium.Env):
    """HandManipulateBlock with the flat observation of the dict's ``observation`` (61 values).

    The goal (``desired_goal``) is not observed and not rewarded: the reward is always 0.0 and
    ``terminated`` always False (the hand never ends an episode, even when the block drops); the
    TimeLimit of the registration (300 steps) truncates. Actions: ``Box(-1, 1, (20,))``.

    Every reset draws a random block orientation (HandManipulateBlock's default); with random
    actions that reset diversity gives most of the orientation coverage (each episode adds only a
    few bins), so ``randomize_initial_rotation=False`` isolates what the policy explores.

    Args:
        randomize_initial_rotation: draw the block's start orientation at random at each reset.
        render_mode: passed to the gymnasium-robotics env.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 25}  # noqa: RUF012 - gym.Env: an instance attribute

    def __init__(self, randomize_initial_rotation: bool = True, render_mode: str | None = None) -> None:
        import_robotics("hand_block")
        from gymnasium_robotics.envs.shadow_dexterous_hand.manipulate_block import MujocoHandBlockEnv

        self.hand_env = MujocoHandBlockEnv(
            target_position="random",
            target_rotation="xyz",
            reward_type="sparse",
            randomize_initial_rotation=bool(randomize_initial_rotation),
            render_mode=render_mode,
        )
        self.render_mode = render_mode
        dim = self.hand_env.observation_space["observation"].shape[0]
        assert dim == OBS_DIM, f"HandManipulateBlock observes {dim} values, expected {OBS_DIM}"
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(dim,), dtype=np.float32)
        self.action_space = self.hand_env.action_space  # Box(-1, 1, (20,), float32)
        self._obs_index = _observation_index(self.hand_env)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        obs, _ = self.hand_env.reset(seed=seed, options=options)
        return obs["observation"].astype(np.float32), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        # BaseRobotEnv.step without its reward, success test and per-joint name look-ups (which
        # cost ~40% of a step); the observation is the same (tests/test_envs_continuous.py).
        hand = self.hand_env
        action = np.asarray(action)
        if action.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {action.shape}")
        box = self.action_space
        assert isinstance(box, gymnasium.spaces.Box)  # the hand's joint targets
        action = np.clip(action, box.low, box.high)
        hand._set_action(action)
        hand._mujoco_step(action)
        hand._step_callback()
        if self.render_mode == "human":
            hand.render()
        return self.observe(), 0.0, False, False, {}

    def observe(self) -> np.ndarray:
        """The current (61,) float32 observation, read straight from MuJoCo's qpos and qvel."""
        data = self.hand_env.data
        return np.concatenate((data.qpos, data.qvel))[self._obs_index].astype(np.float32)

    def render(self) -> Any:
        return self.hand_env.render()

    def close(self) -> None:
        self.hand_env.close()


def _observation_index(hand: Any) -> np.ndarray:
    """(61,) indices into concat(qpos, qvel) giving the hand env's ``observation`` vector."""
    import mujoco

    model, nq = hand.model, hand.model.nq
    robot = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in hand._model_names.joint_names]
    robot = [j for j, n in zip(robot, hand._model_names.joint_names, strict=True) if n.startswith("robot")]
    assert (model.jnt_type[robot] == mujoco.mjtJoint.mjJNT_HINGE).all(), "expected hinge joints only"
    block = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "object:joint")
    q0, v0 = model.jnt_qposadr[block], model.jnt_dofadr[block]
    return np.concatenate([
        model.jnt_qposadr[robot],  # robot joint angles (hinges: one value each)
        nq + model.jnt_dofadr[robot],  # robot joint velocities
        nq + v0 + np.arange(6),  # block velocity (free joint: 6)
        q0 + np.arange(7),  # block position and quaternion (free joint: 7)
    ]).astype(np.int64)


def quat_to_euler_xyz(quat: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (w, x, y, z; any norm > 0) -> (N, 3) Euler angles (a, b, c) in radians.

    Convention: intrinsic x-y-z (MuJoCo's ``eulerseq="xyz"``, the one of gymnasium-robotics'
    ``rotations.quat2euler``): the rotation is ``R = Rx(a) Ry(b) Rz(c)``, i.e. rotate about x,
    then about the new y, then about the newest z. Ranges: a, c in [-pi, pi], b in [-pi/2, pi/2].
    At b = +-pi/2 (gimbal lock) only a + c or a - c is defined; the split is arbitrary.
    """
    q = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    # Entries of R = Rx(a) Ry(b) Rz(c): R02 = sin b, R12 = -sin a cos b, R22 = cos a cos b,
    # R01 = -cos b sin c, R00 = cos b cos c.
    r02 = 2 * (x * z + w * y)
    r12 = 2 * (y * z - w * x)
    r22 = 1 - 2 * (x * x + y * y)
    r01 = 2 * (x * y - w * z)
    r00 = 1 - 2 * (y * y + z * z)
    a = np.arctan2(-r12, r22)
    b = np.arcsin(np.clip(r02, -1.0, 1.0))
    c = np.arctan2(-r01, r00)
    return np.stack([a, b, c], axis=-1)


class HandBlockCoverage(BinCoverage):
    """Orientation bins of the block visited: xyz Euler angles of ``obs[:, QUAT_SLICE]``.

    Each angle of :func:`quat_to_euler_xyz` is binned over the full circle [-180, 180) degrees in
    8 bins of 45 degrees (bin k = [-180 + 45 k, -135 + 45 k), +180 counts as -180); the flat bin
    is ``(ka * 8 + kb) * 8 + kc`` of 8^3 = 512, and ``coverage`` is the fraction of those 512.
    The middle angle b spans only [-90, 90] degrees, so it reaches bins 2..5 (and 6 at exactly
    +90): at most 4 x 8 x 8 = 256 bins are reachable and ``coverage`` stays <= 0.5.

    Note the bin edges sit at multiples of 45 degrees, so a block resting at a face-aligned
    orientation (angles near 0 or +-90) flickers between neighbouring bins; ``offset_deg`` shifts
    all edges (e.g. 22.5 centres the bins on multiples of 45 degrees) if that matters.

    Args:
        bins: bins per angle (8: 45 degrees).
        offset_deg: shift of every bin edge in degrees (0: edges at -180 + 45 k).
    """

    name = "orientation_bins"
    axes = ("euler_x", "euler_y", "euler_z")

    def __init__(self, bins: int = 8, offset_deg: float = 0.0) -> None:
        if int(bins) < 1:
            raise ValueError(f"bins must be an integer >= 1, got {bins!r}")
        self.bins = int(bins)
        self.offset = np.deg2rad(float(offset_deg))
        self.grid_shape = (self.bins,) * 3
        super().__init__()

    def angle_bins(self, euler: np.ndarray) -> np.ndarray:
        """(N, 3) angles in radians -> (N, 3) bins in [0, bins) of the circle from -pi + offset."""
        k = np.floor((euler + np.pi - self.offset) / (2 * np.pi) * self.bins).astype(np.int64)
        return k % self.bins

    def bin_index(self, obs: np.ndarray) -> np.ndarray:
        k = self.angle_bins(quat_to_euler_xyz(obs[:, QUAT_SLICE]))
        return (k[:, 0] * self.bins + k[:, 1]) * self.bins + k[:, 2]
