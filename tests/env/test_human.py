"""The paper's epsilon leash-follower and its variants (DESIGN.md section 3)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from guidepipe.env import core
from guidepipe.env.human import OPPOSITE, human_policy, toward
from guidepipe.env.params import DOWN, LEFT, RIGHT, STAY, UP, EnvParams, HumanParams


def params(**human) -> EnvParams:
    return EnvParams(human=HumanParams(**human))


def games(robot, human, n: int = 1):
    """``n`` open-map games with the robot and human where given."""
    state = core.reset(
        np.tile(human, (n, 1)).astype(float),
        np.full((n, 2), 390.0),
        np.zeros((n, 1, 4)),
        np.zeros((n, 1), dtype=bool),
    )
    return replace(state, robot=np.tile(robot, (n, 1)).astype(float))


def test_toward_picks_the_dominant_axis():
    delta = np.array([[3.0, 1.0], [-3.0, 1.0], [1.0, -3.0], [1.0, 3.0], [0.0, 0.0], [2.0, 2.0]])
    np.testing.assert_array_equal(toward(delta), [RIGHT, LEFT, UP, DOWN, STAY, RIGHT])


def test_taut_leash_is_followed_for_exactly_follow_steps_plus_one():
    p = params(epsilon=0.0)
    state = games((150, 100), (100, 100))  # taut: |r-h| = 50
    rng = np.random.default_rng(0)
    xs, actions = [], []
    for _ in range(8):
        state, _, _, _, info = core.step(p, state, np.array([STAY]), rng)
        xs.append(state.human[0, 0])
        actions.append(int(info["human_action"][0]))
    # 1 + follow_steps moves of 2 toward the robot, then the leash is slack (42 < 49.5): stand still.
    assert actions == [RIGHT] * (p.human.follow_steps + 1) + [STAY] * 4
    assert xs == [102, 104, 106, 108, 108, 108, 108, 108]


def test_follow_steps_continue_even_when_the_leash_goes_slack():
    p = params(epsilon=0.0, follow_steps=5)
    state = games((150, 100), (100, 100))
    rng = np.random.default_rng(0)
    for _ in range(6):
        state, *_ = core.step(p, state, np.array([LEFT]), rng)  # robot walks back toward the human
    assert state.human[0, 0] == 112  # six steps right although the leash went slack after the first


def test_taut_margin_decides_what_counts_as_taut():
    p = params(epsilon=0.0)
    rng = np.random.default_rng(0)
    just_taut = games((149.5, 100), (100, 100))
    just_slack = games((149.4, 100), (100, 100))
    assert human_policy(p, just_taut, rng)[0][0] == RIGHT
    assert human_policy(p, just_slack, rng)[0][0] == STAY


def test_slack_leash_stands_still():
    p = params(epsilon=0.0)
    state = games((130, 120), (100, 100))
    rng = np.random.default_rng(0)
    for _ in range(20):
        state, _, _, _, info = core.step(p, state, np.array([STAY]), rng)
        assert info["human_action"][0] == STAY
    np.testing.assert_array_equal(state.human[0], [100, 100])


def test_epsilon_one_is_uniformly_random():
    p = params(epsilon=1.0)
    action, *_ = human_policy(p, games((150, 100), (100, 100), n=50_000), np.random.default_rng(0))
    freq = np.bincount(action, minlength=5) / action.size
    np.testing.assert_allclose(freq, 0.2, atol=0.01)


def test_random_draws_do_not_depend_on_the_state():
    """Two different batches of games with generators of one seed see the same noise (paired evaluation)."""
    p = params()
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    taut = games((150, 100), (100, 100), n=64)
    slack = replace(games((110, 100), (100, 100), n=64), follow_left=np.full(64, 2))
    for _ in range(5):
        action_a, *_ = human_policy(p, taut, rng_a)
        action_b, *_ = human_policy(p, slack, rng_b)
        assert rng_a.bit_generator.state == rng_b.bit_generator.state
    # Where the human acts at random, it takes the same random action in both.
    rng = np.random.default_rng(7)
    is_random = rng.random(64) < p.human.epsilon
    random_action = rng.integers(0, 5, 64)
    action_a, *_ = human_policy(p, taut, np.random.default_rng(7))
    action_b, *_ = human_policy(p, slack, np.random.default_rng(7))
    np.testing.assert_array_equal(action_a[is_random], random_action[is_random])
    np.testing.assert_array_equal(action_b[is_random], random_action[is_random])


def test_a_random_action_keeps_the_follow_memory():
    p = params(epsilon=1.0)
    state = replace(games((150, 100), (100, 100)), follow_left=np.array([2]), follow_action=np.array([RIGHT]))
    _, follow_left, follow_action = human_policy(p, state, np.random.default_rng(0))
    assert follow_left[0] == 2 and follow_action[0] == RIGHT


def test_hesitant_human_ignores_a_taut_leash_as_often_as_configured():
    taut = games((150, 100), (100, 100), n=40_000)
    never, *_ = human_policy(params(epsilon=0.0, hesitate=1.0), taut, np.random.default_rng(0))
    assert np.all(never == STAY)
    action, *_ = human_policy(params(epsilon=0.0, hesitate=0.33), taut, np.random.default_rng(0))
    assert set(np.unique(action)) == {RIGHT, STAY}
    assert np.mean(action == STAY) == pytest.approx(0.33, abs=0.01)


def test_pulling_human_steps_away_as_often_as_configured():
    taut = games((100, 150), (100, 100), n=40_000)  # robot below: the pull is DOWN
    always, *_ = human_policy(params(epsilon=0.0, pull_away=1.0), taut, np.random.default_rng(0))
    assert np.all(always == OPPOSITE[DOWN]) and OPPOSITE[DOWN] == UP
    action, *_ = human_policy(params(epsilon=0.0, pull_away=0.1), taut, np.random.default_rng(0))
    assert set(np.unique(action)) == {UP, DOWN}
    assert np.mean(action == UP) == pytest.approx(0.1, abs=0.01)


def test_pulling_away_repeats_for_the_follow_steps():
    p = params(epsilon=0.0, pull_away=1.0)
    state = games((150, 100), (100, 100))
    rng = np.random.default_rng(0)
    for _ in range(p.human.follow_steps + 1):
        state, _, _, _, info = core.step(p, state, np.array([STAY]), rng)
        assert info["human_action"][0] == LEFT
    assert info["dragged"][0]  # the robot is dragged along behind the human


def test_paper_human_differs_from_variants_on_the_same_noise():
    taut = games((150, 100), (100, 100), n=2_000)
    paper, *_ = human_policy(params(), taut, np.random.default_rng(3))
    hesitant, *_ = human_policy(params(hesitate=0.33), taut, np.random.default_rng(3))
    pulling, *_ = human_policy(params(pull_away=0.1), taut, np.random.default_rng(3))
    random_rows = np.random.default_rng(3).random(2_000) < 0.12
    # Random actions are shared; only the responses to the leash differ.
    np.testing.assert_array_equal(paper[random_rows], hesitant[random_rows])
    np.testing.assert_array_equal(paper[random_rows], pulling[random_rows])
    assert np.any(paper != hesitant) and np.any(paper != pulling)


def test_collision_causes_tell_random_steps_follow_runs_and_pulls_apart():
    from guidepipe.env.human import FOLLOW_RUN, NO_COLLISION, PULL, RANDOM_STEP, collision_cause

    p = params()
    # Four games, the human at x=100 beside an obstacle whose left side is 2 units past its disc.
    state = core.reset(
        np.full((4, 2), 100.0),
        np.full((4, 2), 390.0),
        np.tile([[100.0 + p.radius + 1.0, 50.0, 40.0, 100.0]], (4, 1, 1)),
        np.ones((4, 1), dtype=bool),
    )
    state = replace(
        state,
        # slack leash; mid follow run to the right; taut leash pulling up (no collision); slack
        robot=np.array([[90.0, 100.0], [90.0, 100.0], [100.0 + p.leash, 40.0], [90.0, 100.0]]),
        follow_left=np.array([0, 2, 0, 0]),
        follow_action=np.array([STAY, RIGHT, STAY, STAY]),
    )
    actions = np.array([RIGHT, RIGHT, UP, LEFT])
    collided = core.blocked(p, state.human + p.step_size * core.DIRECTIONS[actions], state)
    np.testing.assert_array_equal(collided, [True, True, False, False])
    cause = collision_cause(p, state, actions, collided)
    np.testing.assert_array_equal(cause, [RANDOM_STEP, FOLLOW_RUN, NO_COLLISION, NO_COLLISION])

    pulled = replace(state, robot=np.tile([[100.0 + p.leash, 100.0]], (4, 1)))  # taut, due right
    cause = collision_cause(p, pulled, np.full(4, RIGHT), np.array([True, False, False, False]))
    np.testing.assert_array_equal(cause, [PULL, NO_COLLISION, NO_COLLISION, NO_COLLISION])


def test_a_first_step_away_from_the_pull_is_a_pull_for_a_human_that_pulls_away():
    """With human.pull_away it was counted as a random step, with epsilon 0 too."""
    from guidepipe.env.human import PULL, RANDOM_STEP, collision_cause

    # The human at x=100, an obstacle's right side 2 units past its disc on its left, the robot taut
    # to its right: stepping LEFT is pulling away.
    base = params()
    state = core.reset(
        np.full((1, 2), 100.0), np.full((1, 2), 390.0),
        np.array([[[100.0 - base.radius - 1.0 - 40.0, 50.0, 40.0, 100.0]]]), np.ones((1, 1), dtype=bool),
    )  # fmt: skip
    state = replace(state, robot=np.array([[100.0 + base.leash, 100.0]]))
    left = np.array([LEFT])
    assert core.blocked(base, state.human + base.step_size * core.DIRECTIONS[left], state).all()
    pulling = replace(base, human=replace(base.human, pull_away=0.3))
    assert collision_cause(pulling, state, left, np.array([True]))[0] == PULL
    assert collision_cause(base, state, left, np.array([True]))[0] == RANDOM_STEP  # no pulling away: random


def test_a_rollout_counts_each_collision_once_with_its_cause():
    from guidepipe.agents.baseline import BaselineAgent
    from guidepipe.evaluation.rollout import make_suite, play

    rollout = play(BaselineAgent(), make_suite(EnvParams(), 3, 200, seed=7))
    assert rollout.human_collision.any()
    np.testing.assert_array_equal(rollout.collision_cause > 0, rollout.human_collision)


def test_the_taut_margin_follows_the_step_unless_set():
    """DESIGN.md section 3: taut at ``L - step/4``; an explicit human.taut_margin overrides it."""
    rng = np.random.default_rng(0)
    coarse = EnvParams(step_size=4.0, human=HumanParams(epsilon=0.0))
    assert coarse.taut_length == 49.0 and params(epsilon=0.0).taut_length == 49.5
    assert human_policy(coarse, games((149.0, 100), (100, 100)), rng)[0][0] == RIGHT
    assert human_policy(coarse, games((148.9, 100), (100, 100)), rng)[0][0] == STAY
    fixed = EnvParams(step_size=4.0, human=HumanParams(epsilon=0.0, taut_margin=0.5))
    assert fixed.taut_length == 49.5
    assert human_policy(fixed, games((149.0, 100), (100, 100)), rng)[0][0] == STAY
