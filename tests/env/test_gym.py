"""The gymnasium adapter: check_env, registration, presets, determinism, observations, rendering."""

from __future__ import annotations

from dataclasses import asdict, replace
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from omegaconf import OmegaConf

import guidepipe  # noqa: F401  (registers guidepipe/GuideLeash-v0)
from guidepipe.env import core
from guidepipe.env.gym import ENV_ID, GuideLeashEnv, make_params
from guidepipe.env.maps import sample_map
from guidepipe.env.params import EnvParams, HumanParams
from guidepipe.errors import ConfigError, GuidepipeError
from guidepipe.representations import NAMES

CONF = Path(__file__).resolve().parents[2] / "conf"


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"env": "recordings"}, {"n_obstacles": 0}, {"max_steps": 20}, {"repr": "lidar", "history": 2}],
)
def test_check_env_passes(kwargs):
    check_env(gymnasium.make(ENV_ID, **kwargs).unwrapped)


def test_make_gives_the_registered_env():
    env = gymnasium.make(ENV_ID)
    assert isinstance(env.unwrapped, GuideLeashEnv)
    assert env.action_space == gymnasium.spaces.Discrete(5)
    assert env.observation_space.shape == (36,) and env.observation_space.dtype == np.float32
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert info["t"] == 0 and not info["success"]
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
    assert isinstance(reward, float) and reward == pytest.approx(-0.01, abs=0.2)
    assert info["t"] == 1 and isinstance(info["human_action"], int)


@pytest.mark.parametrize("name", ["paper", "recordings"])
def test_presets_mirror_conf_env(name):
    yaml = OmegaConf.to_container(OmegaConf.load(CONF / "env" / f"{name}.yaml"))
    params = asdict(make_params(name))
    for key, value in yaml.items():
        if key != "name":
            assert params[key] == value, key


def test_overrides_reach_the_simulator():
    env = GuideLeashEnv(max_steps=5, goal_radius=20.0, human={"epsilon": 0.0})
    assert env.params == replace(EnvParams(), max_steps=5, goal_radius=20.0, human=HumanParams(epsilon=0.0))
    env.reset(seed=1)
    results = [env.step(4) for _ in range(5)]  # STAY; epsilon=0 and a slack leash: nobody moves
    assert [r[3] for r in results] == [False] * 4 + [True]
    assert not any(r[2] for r in results)


def test_bad_arguments_are_refused_with_a_message():
    with pytest.raises(ConfigError, match="preset"):
        GuideLeashEnv(env="papr")
    with pytest.raises(ConfigError, match="max_step"):
        GuideLeashEnv(max_step=10)
    env = GuideLeashEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="Discrete"):
        env.step(7)


def _episode(seed: int, actions: np.ndarray):
    env = gymnasium.make(ENV_ID, env="recordings")
    obs, _ = env.reset(seed=seed)
    trace = [obs]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(int(a))
        trace.append(np.append(obs, [reward, terminated, truncated]))
        if terminated or truncated:
            break
    return trace


def test_same_reset_seed_same_episode_different_seed_different():
    actions = np.random.default_rng(0).integers(0, 5, 120)
    a, b, c = _episode(3, actions), _episode(3, actions), _episode(4, actions)
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_episode_equals_the_batched_simulator_with_the_same_generator():
    """The env is core.step on a batch of one: the map and the human's noise from one generator."""
    env = GuideLeashEnv(env="recordings")
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(11)  # gymnasium seeds np_random exactly like default_rng
    start, goal, obstacles = sample_map(env.params, 6, rng)
    state = core.reset(start[None], goal[None], obstacles[None], np.ones((1, 6), dtype=bool))
    np.testing.assert_array_equal(obs, env.representation(state)[0])
    for a in np.random.default_rng(1).integers(0, 5, 60):
        obs, reward, terminated, truncated, _ = env.step(int(a))
        state, r, *_ = core.step(env.params, state, np.array([a]), rng)
        np.testing.assert_array_equal(env.state.robot, state.robot)
        np.testing.assert_array_equal(env.state.human, state.human)
        assert reward == r[0]
        if terminated or truncated:
            break


def test_reset_options_play_a_given_map():
    env = GuideLeashEnv()
    obs, _ = env.reset(seed=0, options={"map": ([100, 100], [300, 200], [[150, 50, 40, 40]])})
    np.testing.assert_allclose(obs[:10], [0.25, 1 / 3, 0.25, 1 / 3, 0.75, 2 / 3, 0.375, 1 / 6, 0.1, 0.4 / 3])
    assert obs[30] == 1 and obs[31] == 0


@pytest.mark.parametrize("name", NAMES)
def test_every_representation_passes_check_env(name):
    env = gymnasium.make(ENV_ID, repr=name, render_mode="rgb_array")
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape and obs.dtype == env.observation_space.dtype


def test_observation_is_the_representation_of_the_state():
    env = GuideLeashEnv(repr="egocentric")
    obs, _ = env.reset(seed=2)
    for _ in range(5):
        obs, *_ = env.step(1)
    np.testing.assert_array_equal(obs, env.representation(env.state)[0])


def test_unknown_representation_is_refused():
    with pytest.raises(GuidepipeError, match="repr"):
        GuideLeashEnv(repr="lidr")


def test_rgb_array_render():
    env = gymnasium.make(ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (300, 400, 3) and frame.dtype == np.uint8
    plain = gymnasium.make(ENV_ID)
    plain.reset(seed=0)
    assert plain.render() is None  # no render_mode: nothing drawn


def test_history_observation_shows_the_humans_last_move():
    env = GuideLeashEnv(repr="egocentric", history=2, n_obstacles=0)
    obs, _ = env.reset(seed=3)
    assert not obs[-4:].any()  # nothing moved before the first step
    before = env.state.human.copy()
    obs, *_ = env.step(4)
    moved = (env.state.human - before)[0] / env.params.step_size
    np.testing.assert_allclose(obs[-4:-2], moved)
    np.testing.assert_allclose(obs[-2:], 0.0)
