"""The numpy renderer: shapes, dtypes, which colour lands where, and atomic GIF writing."""

from __future__ import annotations

import numpy as np
import pytest

from guidepipe.env import render as rd
from guidepipe.env.params import EnvParams
from guidepipe.representations import states_from_arrays

PARAMS = EnvParams(goal_radius=37.5)


def scene(n: int = 1):
    """Robot at (100, 150), human 40 to its right, goal at (320, 60), one obstacle, one padding slot."""
    return states_from_arrays(
        robot=np.tile([100.0, 150.0], (n, 1)),
        human=np.tile([140.0, 150.0], (n, 1)),
        goal=[320.0, 60.0],
        obstacles=[[200.0, 200.0, 60.0, 50.0], [0.0, 0.0, 400.0, 300.0]],
        obstacle_mask=[True, False],
    )


def at(image: np.ndarray, x: float, y: float, scale: float = 1.0) -> tuple:
    return tuple(image[int(y * scale), int(x * scale)])


def test_render_shape_and_dtype():
    image = rd.render(PARAMS, scene(), scale=1.0)
    assert image.shape == (300, 400, 3) and image.dtype == np.uint8
    assert rd.render(PARAMS, scene(), scale=0.5).shape == (150, 200, 3)
    batch = rd.render_batch(PARAMS, scene(3), 100, 75)
    assert batch.shape == (3, 75, 100, 3) and batch.dtype == np.uint8


def test_colours_of_each_shape():
    image = rd.render(PARAMS, scene(), scale=1.0)
    assert at(image, 100, 150) == rd.ROBOT
    assert at(image, 140, 150) == rd.HUMAN
    assert at(image, 120, 150) == rd.LEASH  # midway along the leash
    assert at(image, 230, 225) == rd.OBSTACLE
    assert at(image, 320, 60) == rd.GOAL_CENTRE
    assert at(image, 320 + 30, 60) == rd.GOAL_REGION  # inside the 37.5 goal disc
    assert at(image, 320 + 40, 60) == rd.FLOOR
    assert at(image, 20, 20) == rd.FLOOR  # the masked full-map slot is not drawn
    # The robot disc has radius 5: red at 4 units, not at 6.
    assert at(image, 100, 154) == rd.ROBOT and at(image, 100, 157) == rd.FLOOR


def test_human_is_drawn_over_the_robot_on_one_spot():
    state = states_from_arrays([[50.0, 50.0]], [[50.0, 50.0]], [300.0, 200.0], np.zeros((1, 4)), [False])
    image = rd.render(PARAMS, state)
    assert at(image, 50, 50) == rd.HUMAN
    assert not np.any(np.all(image == rd.LEASH, axis=-1))  # no leash between players on one spot


def test_small_renders_keep_players_visible():
    image = rd.render_batch(PARAMS, scene(), 40, 30)[0]  # 10 map units per pixel: discs smaller than a pixel
    assert np.any(np.all(image == rd.ROBOT, axis=-1)) and np.any(np.all(image == rd.HUMAN, axis=-1))


def test_batch_equals_single_renders():
    state = states_from_arrays(
        robot=[[100.0, 150.0], [300.0, 100.0]],
        human=[[130.0, 150.0], [300.0, 140.0]],
        goal=[[50.0, 50.0], [350.0, 250.0]],
        obstacles=np.array([[[10, 10, 50, 50]], [[200, 50, 80, 30]]], float),
        obstacle_mask=[[True], [True]],
    )
    batch = rd.render_batch(PARAMS, state, 100, 75)
    for i in range(2):
        np.testing.assert_array_equal(batch[i], rd.render(PARAMS, state, index=i, scale=0.25))


def test_write_gif_is_atomic_and_readable(tmp_path):
    import imageio.v3 as iio

    state = scene(3)
    state.robot[:, 0] += [0.0, 20.0, 40.0]  # distinct frames (Pillow merges identical ones)
    frames = [rd.render(PARAMS, state, index=i, scale=0.25) for i in range(3)]
    path = rd.write_gif(frames, tmp_path / "gifs" / "game.gif", fps=10)
    assert path.exists() and [p.name for p in path.parent.iterdir()] == ["game.gif"]
    back = iio.imread(path, index=None)
    assert back.shape[0] == 3 and back.shape[1:3] == (75, 100)
    np.testing.assert_array_equal(back[1][..., :3], frames[1])  # palette frames come back exact
    noisy = [np.random.default_rng(i).integers(0, 256, (75, 100, 3), dtype=np.uint8) for i in range(2)]
    other = rd.write_gif(noisy, tmp_path / "gifs" / "noise.gif")  # colours outside the palette
    assert iio.imread(other, index=None).shape[:3] == (2, 75, 100)
    with pytest.raises(ValueError):
        rd.write_gif([], tmp_path / "empty.gif")
    assert not (tmp_path / "empty.gif").exists()
