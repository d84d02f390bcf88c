"""The route hint: the carrot on the map's shortest clear path, per map, cached, mirror-consistent."""

from dataclasses import replace

import numpy as np
import pytest
from test_symmetry import _mirror

from guidepipe.config import ReprConfig
from guidepipe.env.params import EnvParams
from guidepipe.representations import build, route, states_from_arrays
from guidepipe.representations.sampling import random_states
from guidepipe.representations.symmetry import lidar_symmetries

PARAMS = EnvParams(goal_radius=12.5)
REACH = (PARAMS.leash + route.AHEAD) / PARAMS.leash  # the carrot's distance from the human, in leashes


def _state(robot, human, goal, obstacles=()):
    rects = np.array([list(obstacles) or [[0.0, 0.0, 0.0, 0.0]]], dtype=float)
    mask = np.array([[bool(obstacles)] * rects.shape[1]])
    return states_from_arrays(
        np.array([robot], float), np.array([human], float), np.array([goal], float), rects, mask
    )


def test_on_an_open_map_the_carrot_lies_toward_the_goal():
    hint = route.route_hint(PARAMS, _state((130, 150), (100, 150), (300, 150)))[0]
    np.testing.assert_allclose(hint[2:], [REACH, 0.0], atol=0.05)  # carrot - human
    np.testing.assert_allclose(hint[:2], hint[2:] - [30 / PARAMS.leash, 0.0], atol=1e-6)  # carrot - robot


def test_the_carrot_goes_round_a_wall_through_its_gap():
    # A wall from the top down to y=200 between the human and the goal: the way is below it.
    wall = (180.0, 0.0, 40.0, 200.0)
    hint = route.route_hint(PARAMS, _state((100, 100), (100, 100), (300, 100), [wall]))[0]
    assert hint[3] > 0.3 and abs(hint[2]) < hint[3]  # mostly down (y grows downward), not at the wall
    open_map = route.route_hint(PARAMS, _state((100, 100), (100, 100), (300, 100)))[0]
    assert open_map[3] == pytest.approx(0.0, abs=0.05)


def test_a_batch_of_maps_gives_each_game_its_own_route_and_the_cache_changes_nothing():
    states = random_states(PARAMS, 40, n_obstacles=3, seed=2)
    route.clear_cache()
    batch = route.route_hint(PARAMS, states)

    def alone(i):
        route.clear_cache()  # planned afresh, not served from the batch's carrots
        return route.route_hint(PARAMS, states.take(np.array([i])))

    np.testing.assert_array_equal(batch, np.concatenate([alone(i) for i in range(40)]))
    route.clear_cache()
    np.testing.assert_array_equal(route.route_hint(PARAMS, states), batch)


def test_carrots_served_from_the_cache_beside_new_ones_are_the_planned_ones():
    """The hint caches each carrot by map and human spot: a batch that mixes spots seen before and new
    ones (the robot elsewhere) gives what planning it afresh gives."""
    states = random_states(PARAMS, 30, n_obstacles=3, seed=4)
    moved = replace(
        states,
        robot=states.robot + 3.0,
        human=np.where(np.arange(30)[:, None] % 2, states.human + 2.0, states.human),
    )
    route.clear_cache()
    route.route_hint(PARAMS, states)
    mixed = route.route_hint(PARAMS, moved)
    assert len(route._carrots) == 30 + 15
    route.clear_cache()
    np.testing.assert_array_equal(mixed, route.route_hint(PARAMS, moved))


def test_a_subset_of_a_cached_batch_is_served_from_it_with_the_same_fields():
    states = random_states(PARAMS, 12, n_obstacles=3, seed=5)
    rows = np.array([7, 2, 2, 11, 0])  # repeated and reordered, as the lookahead's simulated batches
    subset = states_from_arrays(
        *(
            np.asarray(getattr(states, f))[rows]
            for f in ("robot", "human", "goal", "obstacles", "obstacle_mask")
        )
    )
    route.clear_cache()
    fresh = route.fields_for(PARAMS, subset)
    fresh_hint = route.route_hint(PARAMS, subset)
    route.clear_cache()
    route.fields_for(PARAMS, states)
    served = route.fields_for(PARAMS, subset)
    assert len(route._batches) == 1  # no second batch was combined for the subset
    pos = np.asarray(subset.human, dtype=float)
    np.testing.assert_array_equal(served.distance(pos), fresh.distance(pos))
    np.testing.assert_array_equal(served.path(pos, 30), fresh.path(pos, 30))
    np.testing.assert_array_equal(route.route_hint(PARAMS, subset), fresh_hint)
    assert len(route._batches) == 1


def test_lidar_with_route_appends_four_features_and_records_the_geometry():
    rep = build(ReprConfig(name="lidar", route=True), PARAMS)
    plain = build(ReprConfig(name="lidar"), PARAMS)
    states = random_states(PARAMS, 8, n_obstacles=2, seed=4)
    feats = rep(states)
    assert rep.shape == (plain.shape[0] + route.N_FEATURES,) == feats.shape[1:]
    np.testing.assert_array_equal(feats[:, : plain.shape[0]], plain(states))
    np.testing.assert_array_equal(feats[:, plain.shape[0] :], route.route_hint(PARAMS, states))
    assert {"leash", "step_size", "goal_radius"} <= set(rep.meta()["geometry"])


def test_pixel_refuses_the_route_hint():
    from guidepipe.errors import GuidepipeError

    with pytest.raises(GuidepipeError, match="route"):
        build(ReprConfig(name="pixel", route=True), PARAMS)


@pytest.mark.parametrize(("which", "flip_x", "flip_y"), [(1, False, True), (2, True, False), (3, True, True)])
def test_mirrored_route_features_match_the_mirrored_scene(which, flip_x, flip_y):
    rep = build(ReprConfig(name="lidar", route=True), PARAMS)
    states = random_states(PARAMS, 200, n_obstacles=3, seed=6)
    index, sign, _ = lidar_symmetries(rep.options.n_rays, route=True)[which]
    mirrored = (rep(states)[:, index] * sign)[:, -4:]
    direct = rep(_mirror(states, flip_x, flip_y))[:, -4:]
    # Equal-cost paths round an obstacle are broken one way by the search, so a mirror can pick the
    # other one: most, not all, states agree exactly.
    same = np.all(np.abs(mirrored - direct) < 1e-3, axis=1)
    assert same.mean() > 0.95  # 0.985, 1.0 and 0.985 on these states
