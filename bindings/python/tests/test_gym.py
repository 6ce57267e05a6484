"""Tests of radhar.gym, the Gymnasium environment over the simulator.

The collision table (paper_1000) is built once per process by radhar.gym and shared by
every environment here, so the module costs about one table build.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import radhar
from radhar.gym import ENV_ID, WheelchairEnv, builtin_scenarios, shared_collision_table

WALL_AHEAD = """\
radhar_scenario: 1
name: wall_ahead
description: A wall 1 m ahead of the chair's front; the goal lies behind the chair.
world:
  bounds: [-3.0, -2.0, 3.0, 2.0]
  walls:
    - {name: wall, points: [[1.35, -2.0], [1.35, 2.0]], thickness: 0.1}
start: [0.0, 0.0, 0.0]
goals:
  - {name: behind, pose: [-2.0, 0.0, 0.0], tolerance: [0.3, 3.1416], direction: any}
time_limit: 20
"""

SHORT = """\
radhar_scenario: 1
name: short
description: An empty room with a time limit of one second.
world:
  bounds: [-3.0, -3.0, 3.0, 3.0]
start: [0.0, 0.0, 0.0]
goals:
  - {name: far, pose: [2.5, 2.5, 0.0], tolerance: [0.3, 3.1416], direction: any}
time_limit: 1
"""

NEAR_GOAL = """\
radhar_scenario: 1
name: near_goal
description: An empty room with the goal 1 m ahead.
world:
  bounds: [-3.0, -3.0, 3.0, 3.0]
start: [0.0, 0.0, 0.0]
goals:
  - {name: ahead, pose: [1.0, 0.0, 0.0], tolerance: [0.3, 3.1416], direction: any}
time_limit: 20
"""


@pytest.fixture(scope="module")
def table() -> radhar.CollisionTable:
    return shared_collision_table()


def rollout(
    env: WheelchairEnv, seed: int, actions: np.ndarray
) -> tuple[list[dict[str, np.ndarray]], list[float]]:
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return observations, rewards


def assert_same(a: list[dict[str, np.ndarray]], b: list[dict[str, np.ndarray]]) -> None:
    assert len(a) == len(b)
    for oa, ob in zip(a, b):
        for key in oa:
            assert oa[key].dtype == ob[key].dtype
            assert oa[key].tobytes() == ob[key].tobytes(), key


def test_check_env(table: radhar.CollisionTable) -> None:
    from gymnasium.utils.env_checker import check_env

    env = WheelchairEnv("doorway")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        check_env(env.unwrapped, skip_render_check=True)
    # through gymnasium.make, so that the checker has a spec and tries the render modes too
    env = gymnasium.make(ENV_ID, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def test_spaces_contain_observations(table: radhar.CollisionTable) -> None:
    env = WheelchairEnv("doorway")
    assert env.action_space.shape == (2,) and env.action_space.dtype == np.float32
    assert env.observation_space["free_time"].shape == (env.n_paths,) == (1000,)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert info["status"] == "running" and info["t"] == pytest.approx(0.1)
    rng = np.random.default_rng(0)
    for _ in range(20):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        assert env.observation_space.contains(obs)
        assert isinstance(reward, float) and math.isfinite(reward)
        assert {"status", "intended_plan", "t", "pose", "events", "goal"} <= set(info)
        if terminated or truncated:
            break
    # the goal of doorway, (5.5, 0.3), in the robot frame at the start (0, -1, 0.3)
    first, _ = env.reset(seed=0)
    dx, dy = 5.5, 1.3
    c, s = math.cos(0.3), math.sin(0.3)
    np.testing.assert_allclose(first["goal"][:2], [c * dx + s * dy, -s * dx + c * dy], atol=0.02)
    assert first["goal"][2] == pytest.approx(-0.3, abs=0.01)


def test_same_seed_same_actions_identical(table: radhar.CollisionTable) -> None:
    actions = np.random.default_rng(7).uniform(-1, 1, (30, 2)).astype(np.float32)
    obs_a, rew_a = rollout(WheelchairEnv("corridor"), 42, actions)
    env = WheelchairEnv("corridor")
    rollout(env, 3, actions[:5])  # an earlier, different episode on the same env changes nothing
    obs_b, rew_b = rollout(env, 42, actions)
    assert_same(obs_a, obs_b)
    assert rew_a == rew_b


def test_unseeded_resets_follow_np_random(table: radhar.CollisionTable) -> None:
    actions = np.full((5, 2), 0.5, dtype=np.float32)
    a, b = WheelchairEnv("doorway"), WheelchairEnv("doorway")
    a.reset(seed=11)
    b.reset(seed=11)
    obs_a, _ = a.reset()
    obs_b, _ = b.reset()
    assert_same([obs_a], [obs_b])
    for act in actions:
        assert_same([a.step(act)[0]], [b.step(act)[0]])


def test_different_seed_differs(table: radhar.CollisionTable) -> None:
    actions = np.tile(np.array([0.8, 0.2], dtype=np.float32), (10, 1))
    env = WheelchairEnv("doorway")
    obs_a, _ = rollout(env, 1, actions)
    obs_b, _ = rollout(env, 2, actions)
    differs = any(
        oa[key].tobytes() != ob[key].tobytes()
        for oa, ob in zip(obs_a, obs_b)
        for key in ("free_time", "goal")
    )
    assert differs


def test_forward_increases_x(table: radhar.CollisionTable) -> None:
    env = WheelchairEnv("doorway")
    _, info = env.reset(seed=0)
    x0 = info["pose"][0]
    total = 0.0
    for _ in range(10):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        total += reward
        assert not (terminated or truncated)
    assert info["pose"][0] > x0 + 0.3
    assert obs["velocity"][0] > 0.5
    assert total > 0  # progress toward the goal beats the time cost


def test_nan_action_raises_and_keeps_episode(table: radhar.CollisionTable) -> None:
    env = WheelchairEnv("doorway")
    ref = WheelchairEnv("doorway")
    env.reset(seed=5)
    ref.reset(seed=5)
    act = np.array([0.7, -0.1], dtype=np.float32)
    assert_same([env.step(act)[0]], [ref.step(act)[0]])
    for bad in ([math.nan, 0.0], [0.0, math.inf], [-math.inf, math.nan]):
        with pytest.raises(ValueError):
            env.step(np.array(bad, dtype=np.float32))
    with pytest.raises(ValueError):
        env.step(np.zeros(3, dtype=np.float32))
    # nothing was integrated: the episode goes on exactly as the reference
    for _ in range(3):
        oa, ra, *_ = env.step(act)
        ob, rb, *_ = ref.step(act)
        assert_same([oa], [ob])
        assert ra == rb


def test_out_of_range_action_is_clipped(table: radhar.CollisionTable) -> None:
    env, ref = WheelchairEnv("doorway"), WheelchairEnv("doorway")
    env.reset(seed=9)
    ref.reset(seed=9)
    assert_same([env.step(np.array([3.0, -2.0]))[0]], [ref.step(np.array([1.0, -1.0]))[0]])


def test_collision_terminates_with_negative_reward(table: radhar.CollisionTable) -> None:
    env = WheelchairEnv(radhar.Scenario.parse(WALL_AHEAD))
    obs, _ = env.reset(seed=0)
    assert obs["free_time"].min() < 2.0  # the wall is seen
    for _ in range(100):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["status"] == "collided"
    assert info["contacts"] >= 1 and reward < -5
    assert info["metrics"]["collisions"] >= 1
    assert env.observation_space.contains(obs)
    with pytest.raises(RuntimeError):
        env.step(np.zeros(2, dtype=np.float32))


def test_contact_penalised_without_stop(table: radhar.CollisionTable) -> None:
    env = WheelchairEnv(radhar.Scenario.parse(WALL_AHEAD), seed_config={"stop_on_collision": False})
    env.reset(seed=0)
    rewards: list[float] = []
    infos: list[dict[str, Any]] = []
    for _ in range(25):
        _, reward, terminated, _, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        assert not terminated
        rewards.append(reward)
        infos.append(info)
    hit = [r for r, i in zip(rewards, infos) if i["contacts"]]
    assert hit and all(r < -9 for r in hit)


def test_time_limit_truncates(table: radhar.CollisionTable) -> None:
    env = WheelchairEnv(radhar.Scenario.parse(SHORT), decimation=5)
    env.reset(seed=0)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(2, dtype=np.float32))
        steps += 1
        if terminated or truncated:
            break
        assert steps < 100
    assert truncated and not terminated and info["status"] == "timed_out"
    assert "metrics" in info


def test_success_terminates_with_bonus(table: radhar.CollisionTable) -> None:
    env = WheelchairEnv(radhar.Scenario.parse(NEAR_GOAL))
    env.reset(seed=0)
    for _ in range(50):
        _, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated and info["status"] == "succeeded"
    assert reward > 9 and info["metrics"]["success"]


def test_gymnasium_make(table: radhar.CollisionTable) -> None:
    assert ENV_ID in gymnasium.registry
    env = gymnasium.make(ENV_ID, scenario="elevator", decimation=5)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    assert env.unwrapped.metadata["render_fps"] == pytest.approx(20.0)
    env.close()
    # through the passive checker gymnasium.make wraps around the env, with warnings as errors
    env = gymnasium.make(ENV_ID)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=1)
        for _ in range(5):
            env.step(env.action_space.sample())


def test_render_rgb_array(table: radhar.CollisionTable) -> None:
    env = WheelchairEnv("doorway", render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert isinstance(img, np.ndarray) and img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
    assert max(img.shape[:2]) <= 400
    assert (img == 0).all(axis=2).any()  # walls drawn
    assert WheelchairEnv("doorway").render() is None


def test_scenario_arguments(table: radhar.CollisionTable, tmp_path: Any) -> None:
    assert {"doorway", "corridor", "elevator", "docking", "home_tour"} <= set(builtin_scenarios())
    path = tmp_path / "wall.yaml"
    path.write_text(WALL_AHEAD)
    assert WheelchairEnv(path).scenario.name == "wall_ahead"
    assert WheelchairEnv(str(path)).scenario.name == "wall_ahead"
    with pytest.raises(ValueError, match="built-in"):
        WheelchairEnv("no_such_scenario")
    with pytest.raises(ValueError, match="seed"):
        WheelchairEnv(seed_config={"seed": 3})
    with pytest.raises(ValueError):
        WheelchairEnv(decimation=0)
    with pytest.raises(radhar.ConfigError):
        WheelchairEnv(seed_config={"tick_hz": "fast"})
    env = WheelchairEnv(seed_config={"chair": {"v_max": 0.5}})
    assert env.observation_space["velocity"].high[0] == pytest.approx(0.5)


def test_registration_is_guarded() -> None:
    """Re-running the module (as importlib.reload does) registers nothing twice; runs last
    because the reload resets the module's table cache."""
    import importlib

    import radhar.gym

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gymnasium warns when an id is overridden
        importlib.reload(radhar.gym)
    assert ENV_ID in gymnasium.registry


def test_the_env_checks_paths_with_the_table_of_its_chair(table: radhar.CollisionTable) -> None:
    from radhar import sim

    assert WheelchairEnv("doorway").table is table is sim.default_table()
    whill = sim.chair_preset("whill_model_cr")
    for config, v_max in (
        ({"chair": "whill_model_cr"}, 1.667),
        ({"chair": {"preset": "whill_model_cr", "v_max": 0.8}}, 0.8),
    ):
        env = WheelchairEnv("doorway", seed_config=config, render_mode="rgb_array")
        assert env.table is sim.chair_table("whill_model_cr") is shared_collision_table(config)
        assert [[p.tolist() for p in f.polygons] for f in env.table.footprints] == whill["footprints"]
        assert env.observation_space["velocity"].high[0] == pytest.approx(v_max)
        obs, _ = env.reset(seed=0)
        # The WHILL's own scanners and table see the doorway otherwise than the default chair's.
        default_obs, _ = WheelchairEnv("doorway").reset(seed=0)
        assert not np.array_equal(obs["free_time"], default_obs["free_time"])
        assert obs["free_time"].shape == (env.n_paths,)
        env.step(np.array([0.5, 0.0]))
        assert (env.render() == (40, 80, 220)).all(axis=2).any()  # its footprint drawn
    # A scenario that names its chair brings it.
    scen = radhar.Scenario.parse(NEAR_GOAL + "chair: whill_model_cr\n")
    assert WheelchairEnv(scen).table is sim.chair_table("whill_model_cr")
    with pytest.raises(radhar.ConfigError, match="chair.preset"):
        WheelchairEnv(seed_config={"chair": "tank"})
