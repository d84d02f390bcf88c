"""All representations: shapes, dtypes, ranges, batch invariance, metadata round trips, bad input."""

from __future__ import annotations

import json
from dataclasses import fields, replace

import numpy as np
import pytest

from guidepipe.config import ReprConfig
from guidepipe.env.params import EnvParams, State
from guidepipe.errors import GuidepipeError
from guidepipe.representations import NAMES, build, check_compatible, from_meta, states_from_arrays
from guidepipe.representations.sampling import random_states

PARAMS = EnvParams(goal_radius=12.5, n_obstacles=6)
SHAPES = {"world": (36,), "egocentric": (35,), "pixel": (3, 75, 100), "lidar": (1082,)}
DTYPES = {"world": np.float32, "egocentric": np.float32, "pixel": np.uint8, "lidar": np.float32}
RANGES = {"world": (0.0, 1.0), "egocentric": (-1.0, 1.0), "pixel": (0, 255), "lidar": (-1.0, 1.0)}


def take(state: State, index) -> State:
    return State(**{f.name: getattr(state, f.name)[index] for f in fields(State)})


@pytest.fixture(scope="module")
def states() -> State:
    return random_states(PARAMS, 40, n_obstacles=6, seed=11)


@pytest.mark.parametrize("name", NAMES)
def test_shape_dtype_and_range(name, states):
    rep = build(ReprConfig(name=name), PARAMS)
    obs = rep(states)
    assert rep.name == name
    assert rep.shape == SHAPES[name] and obs.shape == (40, *SHAPES[name])
    assert rep.dtype == DTYPES[name] and obs.dtype == DTYPES[name]
    low, high = RANGES[name]
    assert obs.min() >= low and obs.max() <= high
    assert np.all(np.isfinite(obs.astype(np.float64)))


@pytest.mark.parametrize("name", NAMES)
def test_one_by_one_equals_batch(name, states):
    rep = build(ReprConfig(name=name), PARAMS)
    batch = rep(states)
    single = np.concatenate([rep(take(states, slice(i, i + 1))) for i in range(40)])
    np.testing.assert_array_equal(single, batch)


def test_lidar_batch_larger_than_a_chunk_is_consistent():
    state = random_states(PARAMS, 2100, n_obstacles=6, seed=2)  # spans three chunks of the caster
    rep = build(ReprConfig(name="lidar"), PARAMS)
    np.testing.assert_array_equal(rep(state)[2050:], rep(take(state, slice(2050, None))))


def test_world_and_egocentric_values():
    state = states_from_arrays(
        robot=[[100.0, 150.0]],
        human=[[130.0, 110.0]],
        goal=[200.0, 75.0],
        obstacles=[[0.0, 0.0, 0.0, 0.0], [40.0, 60.0, 20.0, 30.0]],
        obstacle_mask=[False, True],
    )
    world = build(ReprConfig(name="world", max_obstacles=2), PARAMS)(state)[0]
    np.testing.assert_allclose(world[:6], [0.25, 0.5, 0.325, 110 / 300, 0.5, 0.25], rtol=1e-6)
    # The real obstacle moves to the first slot; the padding slot is zeros with mask 0.
    np.testing.assert_allclose(world[6:14], [0.1, 0.2, 0.05, 0.1, 0, 0, 0, 0], rtol=1e-6)
    np.testing.assert_array_equal(world[14:], [1.0, 0.0])
    ego = build(ReprConfig(name="egocentric", max_obstacles=2), PARAMS)(state)[0]
    np.testing.assert_allclose(ego[:4], [30 / 400, -40 / 300, 100 / 400, -75 / 300], rtol=1e-6)
    # Obstacle centre (50, 75) relative to the robot, then half sizes.
    np.testing.assert_allclose(ego[4:12], [-50 / 400, -75 / 300, 10 / 400, 15 / 300, 0, 0, 0, 0], rtol=1e-6)
    np.testing.assert_array_equal(ego[12:14], [1.0, 0.0])
    assert ego[14] == pytest.approx(1.0)  # |(30, -40)| = 50 = leash: taut


@pytest.mark.parametrize("name", NAMES)
def test_from_meta_round_trip(name, states):
    rep = build(ReprConfig(name=name, n_rays=90, pixel_width=40, pixel_height=30, max_obstacles=7), PARAMS)
    meta = json.loads(json.dumps(rep.meta()))  # survives JSON, as in meta.json and checkpoints
    again = from_meta(meta, PARAMS)
    assert again.meta() == rep.meta()
    np.testing.assert_array_equal(again(states), rep(states))


def test_from_meta_keeps_the_training_goal_radius():
    rep = build(ReprConfig(name="lidar"), PARAMS)  # built on the recordings' env (goal radius 12.5)
    evaluation = replace(PARAMS, goal_radius=37.5)
    again = from_meta(rep.meta(), evaluation)
    assert again.geometry.goal_radius == 12.5


def test_from_meta_refuses_another_map_size():
    rep = build(ReprConfig(name="world"), PARAMS)
    with pytest.raises(GuidepipeError, match="width"):
        from_meta(rep.meta(), replace(PARAMS, width=500.0))


def test_from_meta_refuses_incomplete_or_unknown_meta():
    meta = build(ReprConfig(name="lidar"), PARAMS).meta()
    with pytest.raises(GuidepipeError, match="lacks options"):
        from_meta({k: v for k, v in meta.items() if k != "options"}, PARAMS)
    with pytest.raises(GuidepipeError, match="unknown representation"):
        from_meta({**meta, "name": "radar"}, PARAMS)
    with pytest.raises(GuidepipeError, match="schema_version"):
        from_meta({**meta, "schema_version": 99}, PARAMS)


def test_check_compatible_refuses_a_different_representation():
    lidar = build(ReprConfig(name="lidar"), PARAMS).meta()
    check_compatible(lidar, build(ReprConfig(name="lidar"), PARAMS).meta())
    with pytest.raises(GuidepipeError, match=r"name: 'lidar' vs 'world'.*shape"):
        check_compatible(lidar, build(ReprConfig(name="world"), PARAMS).meta())
    with pytest.raises(GuidepipeError, match="options.n_rays: 360 vs 180"):
        check_compatible(lidar, build(ReprConfig(name="lidar", n_rays=180), PARAMS).meta())
    with pytest.raises(GuidepipeError, match="geometry.goal_radius: 12.5 vs 37.5"):
        check_compatible(lidar, build(ReprConfig(name="lidar"), replace(PARAMS, goal_radius=37.5)).meta())


def test_check_compatible_ignores_options_a_representation_does_not_use():
    world = build(ReprConfig(name="world"), PARAMS).meta()
    check_compatible(world, build(ReprConfig(name="world", n_rays=10, pixel_width=3), PARAMS).meta())


def test_build_rejects_bad_config():
    with pytest.raises(GuidepipeError, match="unknown representation"):
        build(ReprConfig(name="sonar"), PARAMS)
    with pytest.raises(GuidepipeError, match="n_rays"):
        build(ReprConfig(name="lidar", n_rays=0), PARAMS)
    with pytest.raises(GuidepipeError, match="max_range"):
        build(
            {
                "name": "lidar",
                "n_rays": 8,
                "max_range": "far",
                "pixel_width": 1,
                "pixel_height": 1,
                "max_obstacles": 1,
            },
            PARAMS,
        )


def test_too_many_obstacles_for_the_slots_is_an_error(states):
    rep = build(ReprConfig(name="egocentric", max_obstacles=4), PARAMS)
    with pytest.raises(GuidepipeError, match="max_obstacles=4"):
        rep(states)


def test_states_from_arrays_broadcasts_one_map_and_checks_input():
    state = states_from_arrays(
        robot=np.zeros((3, 2)) + 10,
        human=np.zeros((3, 2)) + 12,
        goal=[50.0, 60.0],
        obstacles=np.ones((2, 4)),
        obstacle_mask=[True, False],
    )
    assert (
        state.goal.shape == (3, 2)
        and state.obstacles.shape == (3, 2, 4)
        and state.obstacle_mask.shape == (3, 2)
    )
    with pytest.raises(GuidepipeError, match="human has shape"):
        states_from_arrays(np.zeros((3, 2)), np.zeros((2, 2)), [1.0, 1.0], np.ones((1, 4)), [True])
    with pytest.raises(GuidepipeError, match="NaN"):
        states_from_arrays([[np.nan, 1.0]], [[1.0, 1.0]], [1.0, 1.0], np.ones((1, 4)), [True])


def test_the_layout_in_the_metadata_names_every_appended_feature_in_order():
    plain = build(ReprConfig(name="lidar", route=False), PARAMS).meta()["layout"]
    assert "route" not in plain and plain.endswith("goal - robot (2)")
    full = build(ReprConfig(name="lidar", route=True, human_clearance=True, history=2), PARAMS).meta()[
        "layout"
    ]
    assert full.startswith(plain)
    clearance, route, history = (full.index(word) for word in ("clearance", "route hint", "last 2 steps"))
    assert clearance < route < history  # the order __call__ appends them in
