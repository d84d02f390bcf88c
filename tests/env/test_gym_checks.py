"""The gymnasium adapter's refusals: a step after the game ended, an unplayable given map, more
obstacles than the features hold."""

from __future__ import annotations

import numpy as np
import pytest

from guidepipe.env.gym import GuideLeashEnv
from guidepipe.errors import ConfigError

OBSTACLE = [[150, 50, 40, 40]]


def test_a_step_after_the_game_ended_is_refused():
    env = GuideLeashEnv(max_steps=3)
    env.reset(seed=0)
    ended = [env.step(4)[3] for _ in range(3)]
    assert ended == [False, False, True]  # truncated at the step limit
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(4)
    env.reset(seed=1)
    env.step(4)  # a new game plays again


@pytest.mark.parametrize(
    "start, goal, obstacles, words",
    [
        ([160, 60], [300, 200], OBSTACLE, "inside an obstacle or off the map"),
        ([-3, 100], [300, 200], OBSTACLE, "inside an obstacle or off the map"),
        ([100, 100], [120, 110], OBSTACLE, "within the goal radius"),
        ([100, 100], [450, 200], OBSTACLE, "off the 400x300 map"),
        ([20, 20], [300, 200], [[100 * k, 40, 100, 30] for k in range(4)], "no free path"),  # a wall
        ([100, 100], [300, 200], [[150, 50, 40]], "shapes"),
        ([100, 100], [300, np.nan], OBSTACLE, "not a finite number"),
    ],
)
def test_a_given_map_that_cannot_be_played_is_refused(start, goal, obstacles, words):
    env = GuideLeashEnv()
    with pytest.raises(ValueError, match=words):
        env.reset(seed=0, options={"map": (start, goal, obstacles)})


def test_a_playable_given_map_is_played_as_given():
    env = GuideLeashEnv()
    env.reset(seed=0, options={"map": ([100, 100], [300, 200], OBSTACLE)})
    np.testing.assert_array_equal(env.state.human[0], [100, 100])
    np.testing.assert_array_equal(env.state.obstacles[0], OBSTACLE)


@pytest.mark.parametrize("name", ["world", "egocentric"])
def test_more_obstacles_than_the_features_hold_is_refused_when_made(name):
    with pytest.raises(ConfigError, match=r"repr_options=\{'max_obstacles': 8\}"):
        GuideLeashEnv(repr=name, n_obstacles=8)
    env = GuideLeashEnv(repr=name, n_obstacles=8, repr_options={"max_obstacles": 8})
    assert env.observation_space.contains(env.reset(seed=0)[0])
    many = [[20 + 50 * k, 250, 30, 30] for k in range(7)]
    with pytest.raises(ConfigError, match="give a map with at most that many obstacles"):
        GuideLeashEnv(repr=name).reset(seed=0, options={"map": ([100, 100], [300, 150], many)})


def test_a_folder_that_is_no_processed_dataset_is_named_as_such(tmp_path):
    """A raw dataset's folder (or data/processed itself) was told to be deleted and made again."""
    (tmp_path / "raw").mkdir()
    (tmp_path / "raw" / "manifest.json").write_text("{}")
    for given in (tmp_path / "raw", tmp_path / "missing", tmp_path / "raw" / "meta.json"):
        with pytest.raises(ConfigError, match="is not a processed dataset") as err:
            GuideLeashEnv(dataset=str(given))
        assert "Delete" not in str(err.value)


def test_the_vector_env_takes_one_int_seed_and_says_so_for_a_list():
    """A list of seeds failed inside gymnasium ("Seed must be a python integer")."""
    import gymnasium
    import numpy as np

    envs = gymnasium.make_vec("guidepipe/GuideLeash-v0", num_envs=4, vectorization_mode="vector_entry_point")
    with pytest.raises(ValueError, match="give one int, which seeds the maps"):
        envs.reset(seed=[0, 1, 2, 3])
    first, _ = envs.reset(seed=np.int64(3))
    again, _ = envs.reset(seed=3)
    assert np.array_equal(first, again)
