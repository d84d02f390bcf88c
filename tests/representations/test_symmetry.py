"""Mirrored lidar features equal the lidar of the mirrored scene."""

from dataclasses import replace

import numpy as np
import pytest

from guidepipe.env.params import DOWN, LEFT, RIGHT, UP, EnvParams
from guidepipe.representations.lidar import Lidar
from guidepipe.representations.sampling import random_states
from guidepipe.representations.symmetry import lidar_symmetries, symmetries

PARAMS = EnvParams(goal_radius=12.5)


def _mirror(state, flip_x: bool, flip_y: bool):
    def pts(p):
        p = p.copy()
        if flip_x:
            p[:, 0] = PARAMS.width - p[:, 0]
        if flip_y:
            p[:, 1] = PARAMS.height - p[:, 1]
        return p

    rects = state.obstacles.copy()
    if flip_x:
        rects[..., 0] = PARAMS.width - rects[..., 0] - rects[..., 2]
    if flip_y:
        rects[..., 1] = PARAMS.height - rects[..., 1] - rects[..., 3]
    return replace(
        state, robot=pts(state.robot), human=pts(state.human), goal=pts(state.goal), obstacles=rects
    )


@pytest.mark.parametrize(("which", "flip_x", "flip_y"), [(1, False, True), (2, True, False), (3, True, True)])
def test_mirrored_features_equal_features_of_the_mirrored_scene(which, flip_x, flip_y):
    from guidepipe.config import ReprConfig
    from guidepipe.representations import build

    rep = build(ReprConfig(name="lidar"), PARAMS)
    assert isinstance(rep, Lidar)
    state = random_states(PARAMS, 50, n_obstacles=4, seed=5)
    index, sign, _ = lidar_symmetries(rep.options.n_rays)[which]
    mirrored = rep(state)[:, index] * sign
    np.testing.assert_allclose(mirrored, rep(_mirror(state, flip_x, flip_y)), atol=2e-4)


def test_actions_are_mirrored_with_the_scene():
    sym = lidar_symmetries(360)
    assert list(sym[0][2]) == [0, 1, 2, 3, 4]
    assert sym[2][2][LEFT] == RIGHT and sym[2][2][UP] == UP  # left-right mirror
    assert sym[1][2][UP] == DOWN and sym[1][2][LEFT] == LEFT  # top-bottom mirror
    assert symmetries({"name": "pixel", "options": {}}) is None
    assert len(lidar_symmetries(37)) == 2  # odd ray counts have no exact left-right mirror


@pytest.mark.parametrize(("which", "flip_x", "flip_y"), [(1, False, True), (2, True, False), (3, True, True)])
def test_mirrors_hold_with_human_clearance(which, flip_x, flip_y):
    from guidepipe.config import ReprConfig
    from guidepipe.representations import build

    rep = build(ReprConfig(name="lidar", human_clearance=True), PARAMS)
    state = random_states(PARAMS, 50, n_obstacles=4, seed=6)
    index, sign, _ = symmetries(rep.meta())[which]
    np.testing.assert_allclose(rep(state)[:, index] * sign, rep(_mirror(state, flip_x, flip_y)), atol=2e-4)
