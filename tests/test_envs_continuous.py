"""The continuous envs (acrobot, antmaze, hand_block, halfcheetah) and their coverage metrics."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.envs.classic_control.acrobot import AcrobotEnv
from gymnasium.utils.env_checker import check_env
from hydra.utils import instantiate
from omegaconf import OmegaConf

import hx.envs
from hx.envs import acrobot, antmaze, halfcheetah, hand_block

CONF = Path(__file__).resolve().parents[1] / "conf" / "env"
ENVS = {  # config name -> (id, max_episode_steps)
    "acrobot": ("hx/Acrobot-v0", 500),
    "antmaze": ("hx/AntMaze-v0", 300),
    "hand_block": ("hx/HandBlock-v0", 300),
    "halfcheetah": ("hx/HalfCheetah-v0", 1000),
}


@pytest.mark.filterwarnings("ignore:.*A Box observation space m")  # unbounded: allowed here
@pytest.mark.parametrize("name", ENVS)
def test_env_api_spaces_and_no_termination(name):
    env_id, limit = ENVS[name]
    cfg = OmegaConf.load(CONF / f"{name}.yaml").env
    assert cfg.id == env_id and cfg.name == name
    env = gymnasium.make(env_id, max_episode_steps=cfg.max_episode_steps)
    assert env.spec.max_episode_steps == limit == gymnasium.spec(env_id).max_episode_steps
    check_env(env.unwrapped, skip_render_check=True)  # headless: no human rendering here
    obs_space, act_space = env.observation_space, env.action_space
    assert isinstance(obs_space, gymnasium.spaces.Box) and obs_space.dtype == np.float32
    assert len(obs_space.shape) == 1
    assert isinstance(act_space, gymnasium.spaces.Box) and act_space.dtype == np.float32
    assert np.all(act_space.low == -1.0) and np.all(act_space.high == 1.0)
    obs, _ = env.reset(seed=0)
    act_space.seed(0)
    metric = instantiate(OmegaConf.to_container(cfg.metric, resolve=True))  # built from config alone
    metric.update(obs)
    for t in range(1, limit + 1):
        obs, reward, terminated, truncated, _ = env.step(act_space.sample())
        assert obs.dtype == np.float32 and obs.shape == obs_space.shape and np.isfinite(obs).all()
        assert not terminated
        assert truncated == (t == limit)
        if name == "acrobot":
            assert reward in (-1.0, 0.0)
        elif name in ("antmaze", "hand_block"):
            assert reward == 0.0
        metric.update(obs)
    values = metric.values()
    assert 0.0 < values["coverage"] <= 1.0 and f"{metric.name}_visited" in values
    env.close()


# ---------------------------------------------------------------- acrobot
def acrobot_obs(t1, t2, dt1=0.0, dt2=0.0):
    t1, t2 = np.atleast_1d(t1).astype(float), np.atleast_1d(t2).astype(float)
    z = np.zeros_like(t1)
    return np.stack([np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2), z + dt1, z + dt2], axis=1)


def test_acrobot_continuous_torque_matches_book_dynamics():
    ours, book = acrobot.ContinuousAcrobotEnv(), AcrobotEnv()
    ours.reset(seed=3)
    book.reset(seed=3)
    for a, discrete in [(1.0, 2), (-1.0, 0), (0.0, 1), (7.0, 2), (-3.0, 0)]:  # torques clip into [-1, 1]
        obs, *_ = ours.step(np.array([a], dtype=np.float32))
        ref, *_ = book.step(discrete)
        np.testing.assert_array_equal(obs, ref)
    ours.state = np.array([np.pi, 0.0, 0.0, 0.0])  # pointing straight up: the goal, not an end
    obs, reward, terminated, _, _ = ours.step(np.zeros(1, dtype=np.float32))
    assert reward == 0.0 and not terminated


def test_acrobot_coverage_bins_and_tip_height():
    m = acrobot.AcrobotCoverage()
    assert m.grid_shape == (20, 20) and m.n_bins == 400 and m.name == "angle_bins"
    w = 2 * np.pi / 20
    t1 = np.array([0.0, -np.pi, np.pi - 1e-6, -np.pi + 2.5 * w, np.pi])
    t2 = np.array([0.0, -np.pi, 0.5 * w, np.pi - 0.5 * w, np.pi])
    expected = [(10, 10), (0, 0), (19, 10), (2, 19), (0, 0)]  # theta = pi is -pi
    np.testing.assert_array_equal(m.bin_index(acrobot_obs(t1, t2)), [i * 20 + j for i, j in expected])
    heights = acrobot.tip_height(acrobot_obs([0, np.pi, np.pi / 2], [0, 0, -np.pi / 2]))
    np.testing.assert_allclose(heights, [-2, 2, -1], atol=1e-12)  # hanging, upright, first link level
    m.update(acrobot_obs([0.0, 0.0, np.pi / 2], [0.0, 0.0, 0.0]))
    expected = {"coverage": 2 / 400, "angle_bins_visited": 2.0, "max_tip_height": pytest.approx(0.0, abs=1e-12)}
    assert m.values() == expected
    m.update(acrobot_obs(np.pi, 0.0)[0])
    assert m.max_tip_height == pytest.approx(2.0) and m.grid().sum() == 4


# ---------------------------------------------------------------- antmaze
@pytest.fixture(scope="module")
def ant():
    env = gymnasium.make("hx/AntMaze-v0")
    yield env
    env.close()


def max_state_block(x: float, y: float):
    """MAX's ``get_state_block`` (envs/ant.py), restated: blocks with edges at -1, 1, 3, 5 on both
    axes; it names seven of the nine and falls through (None) on the other two. Off the blocks it
    raises."""
    def third(v):
        for k, (lo, hi) in enumerate(((-1, 1), (1, 3), (3, 5))):
            if lo < v < hi:
                return k
        raise ValueError(v)

    named = {(0, 0): 0, (0, 1): 1, (0, 2): 2, (1, 2): 3, (2, 2): 4, (2, 1): 5, (2, 0): 6}
    return named.get((third(x), third(y)))


def block_geoms(env):
    import mujoco

    model = env.unwrapped.maze_env.ant_env.model
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) for i in range(model.ngeom)]
    return [(model.geom_pos[i], model.geom_size[i]) for i, n in enumerate(names) if n and n.startswith("block")]


def test_building_the_maze_leaves_no_xml_file_behind():
    env = gymnasium.make("hx/AntMaze-v0")
    xml = env.unwrapped.maze_env.tmp_xml_file_path  # written by gymnasium-robotics, read by MuJoCo
    assert not os.path.exists(xml)
    env.close()


def test_antmaze_has_maxs_walls_and_open_cells(ant):
    """MAX's ant_maze.xml: 2 x 2 blocks 6 high (half-size 1, 1, 3 at z = 3); with positions measured
    from the start, its open cells are centred at (0,0) (2,0) (4,0) (4,2) (0,4) (2,4) (4,4)."""
    blocks = block_geoms(ant)
    assert len(blocks) == 25 - 7
    for pos, size in blocks:
        np.testing.assert_allclose(size, [1.0, 1.0, 3.0])
        assert pos[2] == pytest.approx(3.0)
    origin = ant.unwrapped.origin
    walls = {tuple(np.round(pos[:2] - origin, 6)) for pos, _ in blocks}
    grid = {(float(x), float(y)) for x in range(-2, 7, 2) for y in range(-2, 7, 2)}
    assert grid - walls == {(0.0, 0.0), (2.0, 0.0), (4.0, 0.0), (4.0, 2.0), (0.0, 4.0), (2.0, 4.0), (4.0, 4.0)}


def test_antmaze_cell_count_equals_maxs_get_state_block_count():
    m = antmaze.AntMazeCoverage()
    assert m.grid_shape == (7,) and len(antmaze.open_cells(antmaze.U_MAZE_7)) == 7
    centres = np.array([(0, 0), (2, 0), (4, 0), (4, 2), (0, 4), (2, 4), (4, 4)], dtype=float)
    rng = np.random.default_rng(0)
    for _trial in range(40):
        picked = centres[rng.choice(7, size=rng.integers(1, 12))]
        xy = picked + rng.uniform(-0.99, 0.99, size=picked.shape)  # inside the picked cells
        obs = np.zeros((len(xy), 29))
        obs[:, antmaze.XY_SLICE] = xy
        m = antmaze.AntMazeCoverage()
        m.update(obs)
        assert m.values()["cells_visited"] == len({max_state_block(x, y) for x, y in xy})
    walls = np.zeros((4, 29))
    walls[:, antmaze.XY_SLICE] = [(0.0, 2.0), (2.0, 2.0), (-2.0, 0.0), (6.5, 4.0)]  # two inner walls, two outside
    np.testing.assert_array_equal(antmaze.AntMazeCoverage().bin_index(walls), -1)
    edges = np.zeros((2, 29))
    edges[:, antmaze.XY_SLICE] = [(0.999, 0.0), (1.001, 0.0)]  # the edge between cells at x = 1
    first, second = antmaze.AntMazeCoverage().bin_index(edges)
    assert first != second and first >= 0 and second >= 0


def test_antmaze_starts_at_the_origin_with_maxs_noise():
    env = gymnasium.make("hx/AntMaze-v0", obs_noise=0.0)
    inner = env.unwrapped.maze_env
    starts = []
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        assert obs.shape == (29,)
        np.testing.assert_allclose(obs[antmaze.XY_SLICE], inner.data.qpos[:2] - env.unwrapped.origin, atol=1e-6)
        starts.append(obs[:2])
    starts = np.array(starts)
    assert np.abs(starts).max() <= 0.1 + 1e-6 and np.abs(starts).max() > 0  # MAX: U(-0.1, 0.1)
    goal = inner.goal.copy()
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
    np.testing.assert_array_equal(inner.goal, goal)  # never reset
    qpos = inner.data.qpos.copy()
    qpos[:2] -= env.unwrapped.origin
    np.testing.assert_allclose(obs, np.concatenate([qpos, inner.data.qvel]), rtol=1e-5, atol=1e-5)
    env.close()
    noisy = gymnasium.make("hx/AntMaze-v0")  # obs_noise 0.02 by default (MAX's env_noise_stdev)
    noisy.reset(seed=0)
    obs, *_ = noisy.step(np.zeros(8, np.float32))
    inner = noisy.unwrapped.maze_env
    clean = np.concatenate([inner.data.qpos - np.r_[noisy.unwrapped.origin, np.zeros(13)], inner.data.qvel])
    assert 0.01 < float(np.std(obs - clean)) < 0.03
    noisy.close()


def test_antmaze_wide_keeps_gymnasium_robotics_geometry():
    cfg = OmegaConf.load(CONF / "antmaze_wide.yaml").env
    kwargs = {k: cfg[k] for k in ("cell_size", "wall_height", "position_noise", "reset_noise_scale", "obs_noise")}
    env = gymnasium.make("hx/AntMaze-v0", **kwargs)
    for _pos, size in block_geoms(env):
        np.testing.assert_allclose(size, [2.0, 2.0, 1.0])  # 4-unit cells, walls 2 high
    m = antmaze.AntMazeCoverage(cell_size=4.0)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        assert m.bin_index(obs[None].astype(np.float64))[0] == m.cells.index(m.start)
    env.close()


def test_missing_robotics_raises_install_hint(monkeypatch):
    # hx.envs.MissingDependency looked up now: tests/test_chain.py reloads hx.envs.
    monkeypatch.setitem(sys.modules, "gymnasium_robotics", None)  # makes the import fail
    for make, name in [(antmaze.AntMazeExploreEnv, "antmaze"), (hand_block.HandBlockExploreEnv, "hand_block")]:
        hint = rf"env={name} needs gymnasium-robotics: pip install 'hx\[robotics\]'"
        with pytest.raises(hx.envs.MissingDependency, match=hint):
            make()
    assert issubclass(hx.envs.MissingDependency, ImportError)


# ---------------------------------------------------------------- hand_block
def quat_axis(deg, axis):
    half = np.deg2rad(deg) / 2
    return np.concatenate([[np.cos(half)], np.sin(half) * np.eye(3)[axis]])


def quat_mul(p, q):
    w1, v1, w2, v2 = p[0], p[1:], q[0], q[1:]
    return np.concatenate([[w1 * w2 - v1 @ v2], w1 * v2 + w2 * v1 + np.cross(v1, v2)])


def test_hand_block_observation_and_quaternion_slice():
    env = gymnasium.make("hx/HandBlock-v0")
    obs, _ = env.reset(seed=0)
    inner = env.unwrapped.hand_env
    assert obs.shape == (hand_block.OBS_DIM,)
    for _ in range(10):
        ref = inner._get_obs()
        np.testing.assert_array_equal(obs, ref["observation"].astype(np.float32))  # the fast read
        goal = ref["achieved_goal"].astype(np.float32)  # block position, quaternion
        np.testing.assert_array_equal(obs[hand_block.QUAT_SLICE], goal[3:7])
        np.testing.assert_array_equal(obs[hand_block.BLOCK_POS_SLICE], goal[:3])
        obs, *_ = env.step(env.action_space.sample())
    env.close()


def test_quat_to_euler_is_intrinsic_xyz():
    from gymnasium_robotics.utils.rotations import quat2euler

    rng = np.random.default_rng(0)
    euler = np.rad2deg(rng.uniform(-np.pi, np.pi, (200, 3)) * [1, 0.5, 1])  # b in [-90, 90]
    q = np.array([quat_mul(quat_mul(quat_axis(a, 0), quat_axis(b, 1)), quat_axis(c, 2)) for a, b, c in euler])
    to_euler = hand_block.quat_to_euler_xyz  # of R = Rx(a) Ry(b) Rz(c), the product above
    np.testing.assert_allclose(to_euler(q), np.deg2rad(euler), atol=1e-9)
    np.testing.assert_allclose(to_euler(-3 * q), np.deg2rad(euler), atol=1e-9)  # any sign and norm
    np.testing.assert_allclose(to_euler(q), quat2euler(q), atol=1e-9)  # gymnasium-robotics' convention
    right_angles = np.array([quat_axis(90, axis) for axis in range(3)])  # 90 degrees about x, y, z
    np.testing.assert_allclose(to_euler(right_angles), np.eye(3) * np.pi / 2, atol=1e-7)


def test_hand_block_coverage_bins():
    m = hand_block.HandBlockCoverage()
    assert m.n_bins == 512 and m.name == "orientation_bins"
    obs = np.zeros((7, hand_block.OBS_DIM))
    turns = [(0, 0), (112.5, 0), (67.5, 1), (-112.5, 2), (-67.5, 1), (179.9, 0), (-179.9, 2)]  # (deg, axis)
    obs[:, hand_block.QUAT_SLICE] = [quat_axis(deg, axis) for deg, axis in turns]
    # bins of (a, b, c): 0 deg -> 4, 112.5 -> 6, 67.5 -> 5, -112.5 -> 1, -67.5 -> 2, +-179.9 -> 7, 0
    expected = [(4, 4, 4), (6, 4, 4), (4, 5, 4), (4, 4, 1), (4, 2, 4), (7, 4, 4), (4, 4, 0)]
    np.testing.assert_array_equal(m.bin_index(obs), [(i * 8 + j) * 8 + k for i, j, k in expected])
    m.update(obs[:1])
    m.update(obs[:1])
    assert m.values() == {"coverage": 1 / 512, "orientation_bins_visited": 1.0}
    q = np.random.default_rng(1).normal(size=(20000, 4))  # uniform random orientations
    obs = np.zeros((20000, hand_block.OBS_DIM))
    obs[:, hand_block.QUAT_SLICE] = q
    m.update(obs)
    assert set(np.nonzero(m.grid().sum(axis=(0, 2)))[0]) == {2, 3, 4, 5}  # b in [-90, 90]
    assert m.visited == 256 and m.coverage == 0.5


# ---------------------------------------------------------------- halfcheetah
def test_halfcheetah_is_halfcheetah_v5():
    ours, ref = gymnasium.make("hx/HalfCheetah-v0"), gymnasium.make("HalfCheetah-v5")
    o1, _ = ours.reset(seed=0)
    o2, _ = ref.reset(seed=0)
    np.testing.assert_array_equal(o1, o2.astype(np.float32))
    model = ours.unwrapped.model
    assert model.joint(0).name == "rootx" and model.joint(2).name == "rooty"
    for a in np.random.default_rng(0).uniform(-1, 1, size=(20, 6)):
        o1, r1, *_ = ours.step(a)
        o2, r2, *_ = ref.step(a)
        assert r1 == r2
    data = ours.unwrapped.data
    assert o1[halfcheetah.PITCH] == np.float32(data.qpos[2]) and o1[halfcheetah.VELOCITY] == np.float32(data.qvel[0])


def test_halfcheetah_coverage_bins_and_clipping():
    m = halfcheetah.HalfCheetahCoverage()
    assert m.grid_shape == (20, 20) and m.extent == (-np.pi, np.pi, -5.0, 15.0)
    pitch_vel = [(0.0, 0.0), (-np.pi, -5.0), (np.pi, 15.0), (2 * np.pi + 0.1, 100.0), (0.1, -100), (-0.01, 4.99)]
    obs = np.zeros((len(pitch_vel), 17))
    obs[:, [halfcheetah.PITCH, halfcheetah.VELOCITY]] = pitch_vel
    # pitch bins of 18 deg from -pi; velocity bins of 1 m/s from -5
    expected = [(10, 5), (0, 0), (0, 19), (10, 19), (10, 0), (9, 9)]
    np.testing.assert_array_equal(m.bin_index(obs), [i * 20 + j for i, j in expected])
    m.update(obs)
    # pitches 0, -pi, pi, 2 pi + 0.1, 0.1, -0.01: the second and third are on the cheetah's back
    values = m.values()
    assert {k: values[k] for k in ("coverage", "pitch_velocity_bins_visited", "upside_down")} == \
        {"coverage": 6 / 400, "pitch_velocity_bins_visited": 6.0, "upside_down": 2 / 6}
    assert values["pitch_abs_mean"] == pytest.approx((0 + np.pi + np.pi + 0.1 + 0.1 + 0.01) / 6)


def test_halfcheetah_upside_down_is_the_share_of_steps_past_a_quarter_turn_and_survives_a_checkpoint():
    m = halfcheetah.HalfCheetahCoverage()
    assert m.values()["upside_down"] == 0.0  # nothing seen yet
    obs = np.zeros((4, 17))
    obs[:, halfcheetah.PITCH] = [np.pi / 2 - 0.01, np.pi / 2 + 0.01, -np.pi / 2 - 0.01, 4 * np.pi + 0.2]
    m.update(obs)  # one flipped forwards, one backwards; two full turns and a bit are upright again
    assert m.values()["upside_down"] == 2 / 4
    again = halfcheetah.HalfCheetahCoverage()
    again.set_state(m.get_state())
    again.update(obs[:1])
    assert again.values()["upside_down"] == 2 / 5
    old = {"counts": m.get_state()["counts"]}  # a checkpoint from before the value existed
    again.set_state(old)
    assert again.values()["upside_down"] == 2 / 5


def test_every_env_is_registered_from_its_yaml_and_a_new_yaml_registers_a_new_env(tmp_path):
    import gymnasium as gym
    import yaml

    from hx import config_dir
    from hx.envs import register_from_config

    for path in (Path(config_dir()) / "env").glob("*.yaml"):
        env = yaml.safe_load(path.read_text())["env"]
        if "id" not in env:  # a variant of another env's yaml (antmaze_wide, chain_supplement)
            continue
        spec = gym.spec(env["id"])
        if "entry_point" in env:
            assert spec.entry_point == env["entry_point"]
        if "max_episode_steps" in env:
            assert spec.max_episode_steps == env["max_episode_steps"], path.name
    (tmp_path / "env").mkdir()
    (tmp_path / "env" / "toy.yaml").write_text(
        "env:\n  id: hx/ToyAcrobot-v0\n  entry_point: hx.envs.acrobot:ContinuousAcrobotEnv\n  max_episode_steps: 7\n")
    assert register_from_config(tmp_path) == ["hx/ToyAcrobot-v0"]
    env = gym.make("hx/ToyAcrobot-v0")
    env.reset(seed=0)
    steps = 0
    while True:
        steps += 1
        if any(env.step(env.action_space.sample())[2:4]):
            break
    assert steps == 7
