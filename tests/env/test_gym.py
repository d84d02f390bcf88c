"""The gymnasium adapter: check_env, registration, presets, determinism, observations, rendering."""

from __future__ import annotations

import re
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


@pytest.mark.parametrize(
    "imports", ["import guidepipe", "import gymnasium, guidepipe", "import guidepipe, gymnasium.spaces"]
)
def test_import_guidepipe_registers_the_env_without_importing_gymnasium(imports):
    """`import guidepipe` imported gymnasium and numpy (0.2 s of every command's start-up, in which a
    Ctrl-C showed a traceback); the env is registered when gymnasium is imported, in either order."""
    import subprocess
    import sys

    script = (
        f"import sys\n{imports}\n"
        "print(sorted({'gymnasium', 'numpy'} & set(sys.modules)))\n"
        "import gymnasium\n"
        f"print(type(gymnasium.make({ENV_ID!r}).unwrapped).__name__)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    imported, made = result.stdout.split("\n")[:2]
    assert imported == ("[]" if imports == "import guidepipe" else "['gymnasium', 'numpy']")
    assert made == "GuideLeashEnv"


LEGACY_FINDER = """
class Legacy:  # a finder of the old protocol (find_module only), which Python 3.11 still accepts
    def find_module(self, name, path=None):
        return None
sys.meta_path.insert(0, Legacy())
"""
FAILING_REGISTER = """
import guidepipe.env.gym_registration as registration
def broken(gymnasium):
    raise RuntimeError("no registry today")
registration.register = broken
"""


@pytest.mark.parametrize(
    ("setup", "made"), [(LEGACY_FINDER, "GuideLeashEnv"), (FAILING_REGISTER, "not registered")]
)
def test_the_registering_import_hook_never_breaks_importing_gymnasium(setup, made):
    """The hook asked every finder for find_spec (an old-protocol finder has none: AttributeError), and a
    failing registration failed gymnasium's own import."""
    import subprocess
    import sys

    script = (
        f"import sys\nimport guidepipe\n{setup}\nimport gymnasium, gymnasium.spaces\n"
        "try:\n"
        f"    print(type(gymnasium.make({ENV_ID!r}).unwrapped).__name__)\n"
        "except gymnasium.error.Error:\n"
        "    print('not registered')\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == made
    if setup is FAILING_REGISTER:
        assert "could not register guidepipe/GuideLeash-v0 with gymnasium: no registry today" in result.stderr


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


@pytest.mark.parametrize("name", NAMES)
def test_repr_presets_in_code_mirror_conf_repr(name, monkeypatch, tmp_path):
    """Without conf/ beside the package (a wheel install) repr="lidar" lost its route hint: 1082
    features, not the 1095 the pipeline's checkpoints take."""
    from guidepipe.env.gym import _preset_options
    from guidepipe.representations.base import Options

    yaml = OmegaConf.to_container(OmegaConf.load(CONF / "repr" / f"{name}.yaml"))
    defaults = asdict(Options())
    from_conf = {k: v for k, v in yaml.items() if k not in ("name", "history") and v != defaults[k]}
    monkeypatch.setenv("GUIDEPIPE_CONF", str(tmp_path / "no-conf"))
    assert _preset_options(name) == from_conf
    if name == "lidar":
        assert GuideLeashEnv(repr="lidar").observation_space.shape == (1095,)


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"leash": -5}, "leash=-5 is out of range"),
        ({"max_steps": 0}, "max_steps=0 is out of range"),
        ({"human": {"epsilon": 1.5}}, "human.epsilon=1.5 is out of range"),
        ({"human": {"follow_steps": -2}}, "human.follow_steps=-2"),
        ({"gamma": 2}, "gamma=2 is out of range"),
        ({"step_size": 0}, "step_size=0 is out of range"),
        ({"obstacle_min": 200}, "obstacle_max=100.0 is out of range"),
        ({"repr_options": {"n_rays": 2.5}}, "repr.n_rays=2.5 is out of range"),
        ({"n_obstacles": -1}, "n_obstacles=-1"),
        ({"human": {"eps": 0.2}}, "unknown human parameter(s) ['eps']"),
        ({"rewards": {"bogus": 1}}, "unknown rewards parameter(s) ['bogus']"),
        ({"rewards": {"goal": float("nan")}}, "rewards.goal=nan is out of range"),  # a reward of nan
        ({"rewards": {"step": "abc"}}, "rewards.step=abc is out of range"),  # numpy's ufunc error at step
        ({"rewards": {"goal": None}}, "rewards.goal=None is out of range"),
    ],
)
def test_values_the_cli_refuses_are_refused_by_the_env_too(kwargs, named):
    """They were played (a leash of -5: a robot that never moves), or failed inside numpy or gymnasium."""
    with pytest.raises(ConfigError) as err:
        gymnasium.make(ENV_ID, **kwargs).reset(seed=0)
    assert named in str(err.value) and str(err.value).startswith("GuideLeashEnv: ")


@pytest.mark.parametrize("action", [1.7, "1", True, np.array([1, 2])])
def test_an_action_that_is_not_one_integer_is_refused(action):
    env = GuideLeashEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="is not one integer of Discrete"):
        env.step(action)
    env.step(np.int64(1))  # numpy integers and a policy's (1,) array are actions
    env.step(np.array([2]))


@pytest.mark.parametrize(
    ("game", "named"),
    [
        (((100, 100), (300, 100), [[150, 0, 20, 250]]), "sides outside 30..100"),
        (((100, 100), (300, 150), [[200, 130, 5, 5]]), "sides outside 30..100"),
        (((100, 100), (300, 150), [[380, 130, 40, 40]]), "is not inside the 400x300 map"),
        (
            ((100, 100), (300, 150), [[280, 130, 40, 40]]),
            "the goal [300.0, 150.0] puts the human's disc inside",
        ),
    ],
)
def test_a_given_map_no_draw_could_give_is_refused(game, named):
    """Such maps were played, and the world features left the observation Box (0.833 > 0.333)."""
    env = GuideLeashEnv(repr="world")
    with pytest.raises(ValueError, match=re.escape(named)):
        env.reset(seed=0, options={"map": game})


def test_features_of_another_state_leave_the_envs_history_alone():
    """features(state) of a batch of another size reset the env's own motion history."""
    kwargs = {"repr": "world", "history": 3, "human": {"epsilon": 0.0}}
    game = ((100, 100), (300, 150), [[200, 30, 40, 40]])
    plain, probed = GuideLeashEnv(**kwargs), GuideLeashEnv(**kwargs)
    for env in (plain, probed):
        env.reset(seed=0, options={"map": game})
    other = GuideLeashEnv(**kwargs)
    other.reset(seed=1)
    for t in range(12):
        if t == 5:
            probed.features(other.unwrapped.state)
        a, b = plain.step(t % 4)[0], probed.step(t % 4)[0]
        assert np.array_equal(a, b), t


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


@pytest.mark.parametrize(
    "name, options, history",
    [
        ("world", {}, 0),
        ("egocentric", {}, 0),
        ("lidar", {"human_clearance": True, "n_rays": 36}, 2),
        ("pixel", {}, 0),
    ],
)
def test_observations_stay_in_the_bounded_box_through_random_games(name, options, history):
    """The Box is finite (check_env warned on +-inf) and holds every observation, terminal ones
    included: collisions into the border, drags, the human's random steps on crowded maps."""
    envs = gymnasium.make_vec(
        ENV_ID,
        num_envs=32,
        vectorization_mode="vector_entry_point",
        repr=name,
        repr_options=options,
        history=history,
        n_obstacles=3,
        human={"epsilon": 0.5},
        max_steps=40,
    )
    space = envs.single_observation_space
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    obs, _ = envs.reset(seed=3)
    rng, outside, collisions = np.random.default_rng(0), 0, 0
    for _ in range(600):
        obs, _, _, _, info = envs.step(rng.integers(0, 5, 32))
        outside += sum(not space.contains(o) for o in obs)
        collisions += int(info["human_collision"].sum())
    assert collisions >= 10 and outside == 0


@pytest.mark.parametrize("name", ["world", "egocentric"])
def test_obstacles_longer_than_the_map_is_high_stay_in_the_box(name):
    """maps.sample_map keeps an obstacle's corner on the map but its side may pass the border when
    obstacle_max exceeds the map's height: the Box took sides up to the map's size."""
    env = GuideLeashEnv(repr=name, height=80, obstacle_max=100)
    inside = [env.observation_space.contains(env.reset(seed=s)[0]) for s in range(20)]
    assert all(inside)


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


def test_repr_options_reach_the_features_and_unknown_ones_are_refused():
    env = GuideLeashEnv(repr="lidar", env="recordings", repr_options={"route": True, "n_rays": 90})
    assert env.observation_space.shape == (3 * 90 + 2 + 4 + 9,)  # rays, goal offset, route hint, pull flags
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    with pytest.raises(ConfigError, match="n_ray"):
        GuideLeashEnv(repr="lidar", repr_options={"n_ray": 90})
    with pytest.raises(
        ConfigError, match="keyword history=k"
    ):  # history= is the argument: not dropped silently
        GuideLeashEnv(repr="lidar", repr_options={"history": 3})


def test_a_named_representation_has_the_pipelines_default_options():
    """repr="lidar" gave the paper's 1082 lidar features while the pipeline's lidar (conf/repr/lidar.yaml)
    has the route hint, so default checkpoints could not be played in a default env."""
    from omegaconf import OmegaConf

    from guidepipe.cli import compose, conf_dir
    from guidepipe.representations import build

    assert OmegaConf.load(conf_dir() / "repr" / "lidar.yaml").route is True
    cfg = compose("evaluate", [])
    pipeline = build(cfg.repr, GuideLeashEnv(repr="lidar").params)
    env = GuideLeashEnv(repr="lidar")
    assert env.observation_space.shape == pipeline.shape == (1095,)
    assert env.representation.meta() == pipeline.meta()
    paper = GuideLeashEnv(repr="lidar", repr_options={"route": False, "pull_safety": False})
    assert paper.observation_space.shape == (1082,)  # the paper's lidar, asked for by name


def test_step_takes_a_policys_one_element_action_array():
    """LearnedAgent.act returns one action per game, shape (1,) for one env; step refused it."""
    env = GuideLeashEnv(repr="world")
    played = []
    for action in (np.array([1]), 1, np.int64(1)):
        env.reset(seed=1)
        played.append(env.step(action)[0])
    assert np.array_equal(played[0], played[1]) and np.array_equal(played[0], played[2])
    with pytest.raises(ValueError):
        env.step(np.array([1, 2]))  # two actions are not one


def test_checkpoint_gives_the_features_the_policy_was_trained_on(tmp_path):
    from guidepipe.agents.learned import LearnedAgent
    from guidepipe.algos.checkpoint import FORMAT, VERSION, atomic_save
    from guidepipe.algos.networks import make_policy
    from guidepipe.representations import build
    from guidepipe.representations.base import Options

    trained_on = make_params("recordings")  # goal radius 12.5, as the default data
    rep = build({**asdict(Options()), "name": "lidar", "route": True, "n_rays": 36}, trained_on)
    policy = make_policy(rep.shape, [8])
    ckpt = {"format": FORMAT, "version": VERSION, "representation": rep.meta(), "obs_shape": list(rep.shape),
            "model": {"name": "bc", "filter": "none", "hidden": [8]}, "policy": policy.state_dict()}  # fmt: skip
    atomic_save(ckpt, tmp_path / "best.pt")
    env = gymnasium.make(ENV_ID, env="paper", checkpoint=str(tmp_path / "best.pt"))
    agent = LearnedAgent.from_checkpoint(tmp_path / "best.pt", env.unwrapped.params)
    obs, _ = env.reset(seed=0)
    agent.reset(env.unwrapped.state)
    for _ in range(20):
        state = env.unwrapped.state
        np.testing.assert_array_equal(obs, rep(state)[0])  # the features built on the training env
        obs, *_ = env.step(int(agent.act(state)[0]))
    assert env.unwrapped.representation.geometry.goal_radius == 12.5  # the training goal disc
    with pytest.raises(ConfigError, match="checkpoint="):
        GuideLeashEnv(repr="lidar", checkpoint=str(tmp_path / "best.pt"))


def _vector(num_envs: int, **kwargs):
    return gymnasium.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode="vector_entry_point", **kwargs)


def test_make_vec_gives_the_batched_vector_env():
    from guidepipe.env.gym_vector import GuideLeashVectorEnv

    envs = _vector(6, repr="lidar", env="recordings")
    assert isinstance(envs, GuideLeashVectorEnv)
    assert isinstance(gymnasium.make_vec(ENV_ID, num_envs=2), GuideLeashVectorEnv)  # the default mode
    assert envs.observation_space.shape == (6, 1095) and envs.action_space.shape == (
        6,
    )  # with the route hint
    obs, info = envs.reset(seed=0)
    assert envs.observation_space.contains(obs) and info["t"].tolist() == [0] * 6
    assert len({tuple(goal) for goal in envs.state.goal}) == 6  # six different maps
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert obs.shape == (6, 1095) and reward.shape == terminated.shape == truncated.shape == (6,)
    assert info["t"].tolist() == [1] * 6 and info["success"].dtype == bool and info["_success"].shape == (6,)
    with pytest.raises(ValueError, match="6 values"):
        envs.step(np.zeros(5, dtype=int))
    with pytest.raises(ValueError, match="no options"):
        envs.reset(options={"map": None})


def test_one_game_of_the_vector_env_is_the_single_env():
    # Same seed, same actions: the vector env's draws (maps, then the human's noise) match the env's.
    single, batch = (
        GuideLeashEnv(repr="egocentric", env="recordings"),
        _vector(1, repr="egocentric", env="recordings"),
    )
    obs, _ = single.reset(seed=5)
    vobs, _ = batch.reset(seed=5)
    actions = np.random.default_rng(1).integers(0, 5, 300)
    for action in actions:
        np.testing.assert_array_equal(vobs[0], obs)
        obs, reward, terminated, truncated, _ = single.step(int(action))
        vobs, vreward, vterminated, vtruncated, _ = batch.step([action])
        assert (vreward[0], vterminated[0], vtruncated[0]) == (reward, terminated, truncated)
        if terminated or truncated:
            break


def test_only_the_games_that_ended_restart():
    envs = _vector(3, max_steps=50, repr="world")
    envs.reset(seed=4)
    envs.step([4, 4, 4])
    envs.state = replace(envs.state, t=np.array([49, 1, 1]))  # game 0 reaches the step limit next
    goals = envs.state.goal.copy()
    _, _, _, truncated, _ = envs.step([4, 4, 4])
    assert truncated.tolist() == [True, False, False]
    _, reward, _, _, info = envs.step([4, 4, 4])
    assert info["t"].tolist() == [0, 3, 3] and reward[0] == 0 and (reward[1:] < 0).all()
    assert not np.allclose(envs.state.goal[0], goals[0]) and np.array_equal(envs.state.goal[1:], goals[1:])


def test_the_vector_env_resets_an_ended_game_on_its_next_step():
    envs = _vector(3, max_steps=4, history=2, repr="lidar")
    envs.reset(seed=2)
    goals = envs.state.goal.copy()
    for _ in range(4):
        _, _, terminated, truncated, _ = envs.step([4, 4, 4])
    assert (terminated | truncated).all()  # every game over by the step limit
    obs, reward, terminated, truncated, info = envs.step([1, 1, 1])  # ignored: new games start
    assert not (terminated | truncated).any() and (reward == 0).all() and info["t"].tolist() == [0, 0, 0]
    assert not np.allclose(envs.state.goal, goals)  # new maps
    assert (envs.state.robot == envs.state.human).all()  # both on the start spot
    assert np.all(obs[:, -4:] == 0)  # the human's motion history starts afresh
    _, reward, *_ = envs.step([4, 4, 4])
    assert (reward < 0).all()  # playing again
