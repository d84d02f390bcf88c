"""Motion history (repr.history): hand-made moves, the live buffer, mirrors, refusals."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from guidepipe.config import ReprConfig
from guidepipe.env.params import EnvParams
from guidepipe.errors import GuidepipeError
from guidepipe.representations import build, from_meta, states_from_arrays
from guidepipe.representations.clearance import human_clearance
from guidepipe.representations.history import PastPositions, motion_features, past_from_frames
from guidepipe.representations.sampling import random_states
from guidepipe.representations.symmetry import lidar_symmetries, symmetries

PARAMS = EnvParams(goal_radius=12.5)
NO_OBSTACLE = (np.zeros((0, 4)), np.zeros(0, dtype=bool))


def _state(robot, human):
    return states_from_arrays(
        np.array([robot], float), np.array([human], float), (200.0, 150.0), *NO_OBSTACLE
    )


def test_motion_features_are_the_human_moves_newest_first_in_steps():
    # past (oldest first): human at (10,10) then (12,10); now (12,12): moves newest first (0,1), (1,0)
    past = np.array([[[0, 0, 10, 10], [0, 0, 12, 10]]], float)
    np.testing.assert_array_equal(motion_features(_state((50, 50), (12, 12)), past, 2.0), [[0, 1, 1, 0]])


def test_past_from_frames_repeats_each_episode_start():
    episode = np.array([0, 0, 0, 1, 1])
    human = np.array([[0, 0], [2, 0], [4, 0], [9, 9], [9, 11]], float)
    past = past_from_frames(episode, np.zeros((5, 2)), human, history=2)
    # row 2 sees rows 0, 1; row 1 sees row 0 twice (nothing before the start); episode 1 restarts
    np.testing.assert_array_equal(past[2, :, 2:], [[0, 0], [2, 0]])
    np.testing.assert_array_equal(past[1, :, 2:], [[0, 0], [0, 0]])
    np.testing.assert_array_equal(past[3, :, 2:], [[9, 9], [9, 9]])
    np.testing.assert_array_equal(past[4, :, 2:], [[9, 9], [9, 9]])


def test_live_buffer_matches_the_recorded_past():
    human = np.array([[0, 0], [2, 0], [4, 0], [4, 2]], float)
    robot = human + 30.0
    recorded = past_from_frames(np.zeros(4, int), robot, human, history=3)
    buffer = PastPositions(3)
    for t in range(4):
        state = _state(robot[t], human[t])
        if t == 0:
            buffer.reset(state)
        np.testing.assert_array_equal(buffer.get(state)[0], recorded[t])
        buffer.push(state)


def test_history_extends_the_features_and_the_metadata():
    rep = build(ReprConfig(name="lidar", history=3), PARAMS)
    assert rep.shape == (3 * 360 + 2 + 6,)
    state = random_states(PARAMS, 4, n_obstacles=2, seed=1)
    past = np.repeat(np.concatenate([state.robot, state.human], axis=1)[:, None], 3, axis=1)
    obs = rep(state, past)
    assert obs.shape == (4, rep.shape[0]) and not obs[:, -6:].any()  # standing still: no moves
    np.testing.assert_array_equal(obs[:, :-6], build(ReprConfig(name="lidar"), PARAMS)(state))
    meta = rep.meta()
    assert meta["options"]["history"] == 3 and meta["geometry"]["step_size"] == 2.0
    assert from_meta(meta, PARAMS).shape == rep.shape


def test_history_needs_the_past_and_flat_features():
    rep = build(ReprConfig(name="world", history=2), PARAMS)
    with pytest.raises(GuidepipeError, match="needs the past positions"):
        rep(random_states(PARAMS, 2, n_obstacles=1, seed=0))
    with pytest.raises(GuidepipeError, match="repr.history=2 appends flat features") as err:
        build(ReprConfig(name="pixel", history=2), PARAMS)
    assert "add repr.history=0 for pixel" in str(err.value) and "route" not in str(err.value)
    with pytest.raises(GuidepipeError, match="history"):
        build(ReprConfig(name="lidar", history=-1), PARAMS)


def test_metadata_without_history_reads_as_no_history():
    meta = build(ReprConfig(name="lidar"), PARAMS).meta()
    del meta["options"]["history"]  # written before the option existed
    assert from_meta(meta, PARAMS).options.history == 0


def test_mirrors_flip_the_human_moves():
    rep = build(ReprConfig(name="lidar", n_rays=8, history=2), PARAMS)
    sym = symmetries(rep.meta())
    assert sym is not None and len(sym[0][0]) == rep.shape[0]
    index, sign, _ = lidar_symmetries(8, 2)[2]  # left-right: every x negated, every y kept
    past = np.array([[[0, 0, 10, 10], [0, 0, 12, 10]]], float)
    obs = rep(_state((50, 50), (12, 12)), past)
    np.testing.assert_array_equal((obs[:, index] * sign)[0, -4:], [0, 1, -1, 0])


def test_human_clearance_by_hand():
    # human at (100, 100) radius 5; a 20x20 box at x 120..140, y 98..118: right run 15, others to the walls
    state = states_from_arrays(
        np.array([[60.0, 100.0]]), np.array([[100.0, 100.0]]), (300.0, 200.0),
        np.array([[120.0, 98.0, 20.0, 20.0]]), np.array([True]),
    )  # fmt: skip
    free = human_clearance(state, radius=5.0, wall_margin=0.0, width=400.0, height=300.0, max_range=400.0)
    np.testing.assert_allclose(free[0] * 400.0, [100.0, 15.0, 100.0, 200.0])
    # passing 4 units beside a corner: the disc touches sqrt(25 - 16) = 3 units before the face
    state = replace(state, human=np.array([[100.0, 94.0]]))
    free = human_clearance(state, 5.0, 0.0, 400.0, 300.0, 400.0)
    np.testing.assert_allclose(free[0, 1] * 400.0, 20.0 - 3.0)


def test_clearance_features_and_mirrors():
    rep = build(ReprConfig(name="lidar", n_rays=8, human_clearance=True, history=1), PARAMS)
    assert rep.shape == (3 * 8 + 2 + 4 + 2,)
    state = states_from_arrays(
        np.array([[60.0, 100.0]]), np.array([[100.0, 100.0]]), (300.0, 200.0),
        np.array([[120.0, 98.0, 20.0, 20.0]]), np.array([True]),
    )  # fmt: skip
    past = np.array([[[60.0, 100.0, 98.0, 100.0]]])
    obs = rep(state, past)[0]
    np.testing.assert_allclose(
        obs[26:30] * rep.options.max_range, [100.0, 15.0, 100.0, 133.333333], rtol=1e-5
    )
    index, sign, actions = lidar_symmetries(8, 1, True)[2]  # left-right mirror
    mirrored = obs[index] * sign
    np.testing.assert_array_equal(mirrored[26:30], obs[[27, 26, 28, 29]])
    np.testing.assert_array_equal(mirrored[30:], [-1.0, 0.0])
    assert rep.meta()["geometry"]["wall_margin"] == 0.0
