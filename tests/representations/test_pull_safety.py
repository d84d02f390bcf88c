"""Pull safety: which human runs along an axis are clear, and which robot moves leave a taut leash along
an unsafe one; a pure function of the state, mirrored like the actions."""

from dataclasses import replace

import numpy as np
import pytest
from test_route import _state
from test_symmetry import _mirror

from guidepipe.config import ReprConfig
from guidepipe.env.params import DOWN, LEFT, RIGHT, STAY, UP, EnvParams, HumanParams
from guidepipe.errors import GuidepipeError
from guidepipe.representations import build, check_compatible, from_meta, pull_safety
from guidepipe.representations.base import HUMAN_RULES
from guidepipe.representations.sampling import random_states
from guidepipe.representations.symmetry import symmetries

PARAMS = EnvParams(goal_radius=12.5)


def test_on_an_open_map_only_the_runs_toward_the_goal_are_safe():
    safe = pull_safety.safe_axes(PARAMS, _state((130, 150), (100, 150), (300, 250)))[0]
    assert safe[RIGHT] and safe[DOWN] and not safe[LEFT] and not safe[UP]


def test_a_run_into_an_obstacle_is_unsafe_and_so_is_a_move_that_pulls_the_human_into_it():
    # The goal lies right, behind an obstacle whose left face is 8 units right of the human's disc.
    block = (100.0 + PARAMS.radius + 8.0, 100.0, 40.0, 100.0)
    state = _state((100.0 + PARAMS.leash - 1.0, 150.0), (100.0, 150.0), (300.0, 150.0), [block])
    features = pull_safety.pull_safety(PARAMS, state)[0]
    safe, unsafe_move = features[:4], features[4:]
    assert safe[RIGHT] == 0.0  # 4 steps of 2 units reach the face (and the 1-unit margin)
    assert unsafe_move[RIGHT] == 1.0  # one step right makes the leash taut toward the obstacle
    assert unsafe_move[LEFT] == 0.0  # a step back leaves it slack
    assert unsafe_move[STAY] == 0.0  # 1 unit short of taut


def test_a_move_that_leaves_the_leash_taut_along_a_safe_axis_is_not_flagged():
    state = _state((100.0 + PARAMS.leash - 1.0, 150.0), (100.0, 150.0), (300.0, 150.0))
    features = pull_safety.pull_safety(PARAMS, state)[0]
    assert features[RIGHT] == 1.0 and features[4 + RIGHT] == 0.0
    assert features[4 + UP] == 0.0 and features[4 + DOWN] == 0.0  # still slack after a sideways step


def test_lidar_with_pull_safety_appends_nine_flags_after_the_route_hint():
    rep = build(ReprConfig(name="lidar", route=True, pull_safety=True), PARAMS)
    plain = build(ReprConfig(name="lidar", route=True), PARAMS)
    states = random_states(PARAMS, 30, n_obstacles=3, seed=7)
    feats = rep(states)
    assert rep.shape == (plain.shape[0] + pull_safety.N_FEATURES,) == feats.shape[1:]
    np.testing.assert_array_equal(feats[:, : plain.shape[0]], plain(states))
    np.testing.assert_array_equal(feats[:, plain.shape[0] :], pull_safety.pull_safety(PARAMS, states))
    low, high = rep.bounds()
    assert np.all(feats >= low) and np.all(feats <= high)
    assert "pull safety" in rep.meta()["layout"]


@pytest.mark.parametrize(("which", "flip_x", "flip_y"), [(1, False, True), (2, True, False), (3, True, True)])
def test_mirrored_pull_flags_match_the_mirrored_scene(which, flip_x, flip_y):
    rep = build(ReprConfig(name="lidar", route=True, pull_safety=True, history=1), PARAMS)
    states = random_states(PARAMS, 200, n_obstacles=3, seed=6)
    index, sign, _ = symmetries(rep.meta())[which]
    past = np.zeros((200, 1, 4))
    mirrored = rep(states, past)[:, index] * sign
    direct = rep(_mirror(states, flip_x, flip_y), past)
    block = slice(-2 - pull_safety.N_FEATURES, -2)  # the flags sit before the history's dx, dy
    # The route field breaks equal-cost ties one way, so a mirror can differ where a run's end is a tie.
    same = np.all(mirrored[:, block] == direct[:, block], axis=1)
    assert same.mean() > 0.995  # 0.9975-1.0 on these states: ties in the route field


def test_pixel_refuses_pull_safety():
    with pytest.raises(GuidepipeError, match="pull_safety"):
        build(ReprConfig(name="pixel", pull_safety=True), PARAMS)


def _human(**rules) -> EnvParams:
    return replace(PARAMS, human=HumanParams(**rules))


# A short obstacle right of the human, the goal down and right: a run right of 4 steps (the default
# follow_steps 3) ends 1 unit clear of it, one of 6 steps does not.
RUN_SCENE = ((149.0, 150.0), (100.0, 150.0), (300.0, 250.0), [(120.0, 140.0, 40.0, 20.0)])


def test_the_flags_simulate_the_configured_humans_follow_run():
    state = _state(*RUN_SCENE)
    assert pull_safety.safe_axes(PARAMS, state)[0, RIGHT]
    assert not pull_safety.safe_axes(_human(follow_steps=5), state)[0, RIGHT]


def test_the_flags_use_the_configured_humans_taut_margin():
    # Right is unsafe (the obstacle's face is 7 units from the human's disc); the robot is 49.2 away.
    state = _state((149.2, 150.0), (100.0, 150.0), (300.0, 250.0), [(112.0, 140.0, 40.0, 20.0)])
    assert pull_safety.pull_safety(PARAMS, state)[0, 4 + STAY] == 0.0  # taut from 49.5
    assert pull_safety.pull_safety(_human(taut_margin=1.0), state)[0, 4 + STAY] == 1.0  # taut from 49


def test_a_representation_keeps_the_data_humans_rules_in_its_metadata():
    cfg = ReprConfig(name="lidar", route=True, pull_safety=True)
    data_human = _human(follow_steps=5, taut_margin=1.0)
    rep = build(cfg, data_human)
    assert {"follow_steps": 5.0, "taut_margin": 1.0}.items() <= rep.meta()["geometry"].items()
    state = _state(*RUN_SCENE)
    # rebuilt for an env whose human has the default rules, it still computes the data's flags
    rebuilt = from_meta(rep.meta(), PARAMS)
    np.testing.assert_array_equal(rebuilt(state), rep(state))
    assert not np.array_equal(build(cfg, PARAMS)(state), rep(state))
    # without the flags the rules change nothing, so they are not part of the metadata
    assert "follow_steps" not in build(ReprConfig(name="lidar", route=True), data_human).meta()["geometry"]


def test_metadata_written_before_the_rules_were_stored_reads_as_the_default_rules():
    cfg = ReprConfig(name="lidar", route=True, pull_safety=True)
    meta = build(cfg, PARAMS).meta()
    older = {**meta, "geometry": {k: v for k, v in meta["geometry"].items() if k not in HUMAN_RULES}}
    state = _state(*RUN_SCENE)
    # what that code computed: the default rules, whatever the env's human
    rebuilt = from_meta(older, _human(follow_steps=5))
    np.testing.assert_array_equal(rebuilt(state), build(cfg, PARAMS)(state))
    check_compatible(older, meta)  # a model of such data reads the same features as new default data
    with pytest.raises(GuidepipeError, match="follow_steps"):
        check_compatible(older, build(cfg, _human(follow_steps=5)).meta())


def test_a_geometry_built_with_its_defaults_names_the_default_rules():
    from guidepipe.representations.base import Geometry, Options
    from guidepipe.representations.lidar import Lidar

    geometry = Geometry(width=400.0, height=300.0, radius=5.0, goal_radius=12.5, leash=50.0)
    rep = Lidar(Options(route=True, pull_safety=True), geometry)
    assert {"follow_steps": 3.0, "taut_margin": 0.5}.items() <= rep.meta()["geometry"].items()
    state = _state(*RUN_SCENE)
    np.testing.assert_array_equal(from_meta(rep.meta(), PARAMS)(state), rep(state))
