"""Each rule of DESIGN.md section 2 in a hand-built scenario with a known outcome.

Every scenario is one game on the paper's geometry (400x300 map, radius 5, step 2, leash 50,
goal radius 37.5) with both players' actions given explicitly, so the outcome is exact.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from guidepipe.env import core
from guidepipe.env.params import DOWN, LEFT, RIGHT, STAY, UP, EnvParams

P = EnvParams()
STEP = P.rewards.step
BUMP = P.rewards.robot_collision
FAR_GOAL = (390.0, 290.0)


def game(robot, human, obstacles=(), goal=FAR_GOAL, t=0):
    """One game with the robot and human where given (reset puts both on the start spot)."""
    k = max(len(obstacles), 1)
    rects = np.zeros((1, k, 4))
    mask = np.zeros((1, k), dtype=bool)
    for i, rect in enumerate(obstacles):
        rects[0, i], mask[0, i] = rect, True
    state = core.reset(np.array([human], float), np.array([goal], float), rects, mask)
    return replace(state, robot=np.array([robot], float), t=np.array([t]))


def play(state, robot_action, human_action, params=P):
    """One step of one game; returns (state, reward, terminated, truncated, info) as scalars."""
    state, reward, term, trunc, info = core.step_with_human(
        params, state, np.array([robot_action]), np.array([human_action])
    )
    return state, float(reward[0]), bool(term[0]), bool(trunc[0]), {k: v[0] for k, v in info.items()}


def assert_at(state, robot=None, human=None):
    if robot is not None:
        np.testing.assert_allclose(state.robot[0], robot, rtol=0, atol=1e-12)
    if human is not None:
        np.testing.assert_allclose(state.human[0], human, rtol=0, atol=1e-12)


def test_free_move_moves_one_step_in_each_direction():
    for action, expected in [(LEFT, (98, 100)), (RIGHT, (102, 100)), (UP, (100, 98)), (DOWN, (100, 102))]:
        state, reward, term, trunc, info = play(game((100, 100), (100, 100)), action, STAY)
        assert_at(state, robot=expected, human=(100, 100))
        assert reward == pytest.approx(STEP)
        assert not (term or trunc or info["robot_bumped"] or info["dragged"])
        assert state.t[0] == 1


def test_robot_stay_and_human_move_together():
    state, reward, *_ = play(game((120, 100), (100, 100)), STAY, RIGHT)
    assert_at(state, robot=(120, 100), human=(102, 100))
    assert reward == pytest.approx(STEP)


M = P.wall_margin  # how far inside the border a centre must stay (0: the original game's rule)


@pytest.mark.parametrize(
    "robot, human, action",
    [
        ((M, 100), (M + 20, 100), LEFT),
        ((400 - M, 100), (380 - M, 100), RIGHT),
        ((100, M), (100, M + 20), UP),
        ((100, 300 - M), (100, 280 - M), DOWN),
    ],
)
def test_wall_rejects_robot_move_with_a_bump(robot, human, action):
    state, reward, term, trunc, info = play(game(robot, human), action, STAY)
    assert_at(state, robot=robot, human=human)
    assert info["robot_bumped"] and not (term or trunc)
    assert reward == pytest.approx(BUMP + STEP)


def test_robot_may_reach_the_wall():
    state, _, _, _, info = play(game((M + 2, 100), (M + 20, 100)), LEFT, STAY)
    assert_at(state, robot=(M, 100))
    assert not info["robot_bumped"]


def test_whole_disc_wall_rule_when_configured():
    whole_disc = replace(P, wall_margin=P.radius)
    state, *_, info = play(game((6, 100), (20, 100)), LEFT, STAY, whole_disc)
    assert_at(state, robot=(6, 100))
    assert info["robot_bumped"]
    state, _, term, *_ = play(game((6, 100), (6, 100)), STAY, LEFT, whole_disc)
    assert term


def test_obstacle_bump_robot_stays_with_penalty_not_terminal():
    # Robot disc edge at 109, obstacle face at 110: one step right would overlap by 1.
    state, reward, term, trunc, info = play(game((104, 100), (80, 100), [(110, 90, 20, 20)]), RIGHT, STAY)
    assert_at(state, robot=(104, 100), human=(80, 100))
    assert info["robot_bumped"] and not (term or trunc or state.done[0])
    assert reward == pytest.approx(-0.1 - 0.01)


def test_robot_may_slide_along_an_obstacle_face():
    # Touching the top face (distance exactly radius) is not an overlap.
    state, _, _, _, info = play(game((100, 85), (100, 60), [(80, 90, 40, 20)]), RIGHT, STAY)
    assert_at(state, robot=(102, 85))
    assert not info["robot_bumped"]


def test_leash_through_obstacle_rejects_the_move():
    # The leash (100,100)-(100,140) passes left of the thin bar at x>=100.5; after the robot's step
    # right the segment (102,100)-(100,140) would cross it at y in [118,122].
    bar = [(100.5, 118, 10, 4)]
    before = game((100, 100), (100, 140), bar)
    state, reward, term, _, info = play(before, RIGHT, STAY)
    assert_at(state, robot=(100, 100), human=(100, 140))
    assert info["robot_bumped"] and not term
    assert reward == pytest.approx(BUMP + STEP)
    # Moving left keeps the leash clear of the bar: accepted.
    state, *_ = play(before, LEFT, STAY)
    assert_at(state, robot=(98, 100))


def test_axis_aligned_leash_through_obstacle_rejects_the_move():
    # After the step right the leash is vertical, x=100 from y=100 to 140, through the bar's inside.
    state, _, _, _, info = play(game((98, 140), (100, 100), [(99.5, 118, 10, 4)]), RIGHT, STAY)
    assert_at(state, robot=(98, 140))
    assert info["robot_bumped"]
    # A leash lying along the bar's face (x=100) grazes it: allowed.
    state, _, _, _, info = play(game((98, 140), (100, 100), [(100, 118, 10, 4)]), RIGHT, STAY)
    assert_at(state, robot=(100, 140))
    assert not info["robot_bumped"]


def test_robot_moving_away_on_a_taut_leash_stays_without_bump():
    state, reward, term, _, info = play(game((150, 100), (100, 100)), RIGHT, STAY)
    assert_at(state, robot=(150, 100))
    assert not info["robot_bumped"] and not term
    assert reward == pytest.approx(STEP)


def test_robot_at_taut_leash_may_still_move_sideways_on_the_circle():
    # Sideways from a taut leash the whole step would overshoot, so it stops at the taut point: 0.
    state, *_ = play(game((150, 100), (100, 100)), DOWN, STAY)
    assert_at(state, robot=(150, 100))
    # Toward the human is always free.
    state, *_ = play(game((150, 100), (100, 100)), LEFT, STAY)
    assert_at(state, robot=(148, 100))


def test_overshooting_move_stops_at_the_taut_point():
    state, *_, info = play(game((149, 100), (100, 100)), RIGHT, STAY)
    assert_at(state, robot=(150, 100))
    # Diagonal leash (39, 30): the step right stops at x offset sqrt(50^2 - 30^2) = 40.
    state, *_, info = play(game((139, 130), (100, 100)), RIGHT, STAY)
    assert_at(state, robot=(140, 130))
    assert np.hypot(*(state.robot[0] - state.human[0])) == pytest.approx(50.0, abs=1e-12)
    assert not info["robot_bumped"]


def test_overshoot_is_measured_from_the_moved_human():
    # The human steps toward the robot first, so the robot's full step fits again.
    state, *_ = play(game((150, 100), (100, 100)), RIGHT, RIGHT)
    assert_at(state, robot=(152, 100), human=(102, 100))


def test_human_walking_away_drags_robot_to_the_projected_point():
    state, reward, term, _, info = play(game((150, 100), (100, 100)), DOWN, LEFT)
    assert_at(state, robot=(148, 100), human=(98, 100))  # robot's own move is not executed
    assert info["dragged"] and not info["human_held"] and not info["robot_bumped"] and not term
    assert reward == pytest.approx(STEP)
    # Diagonal: project r=(130,140) onto the disc of radius 50 around h'=(100,98).
    state, *_, info = play(game((130, 140), (100, 100)), STAY, UP)
    rel = np.array([30.0, 42.0])
    expected = np.array([100.0, 98.0]) + rel * 50.0 / np.sqrt(30.0**2 + 42.0**2)
    assert_at(state, robot=expected, human=(100, 98))
    assert np.hypot(*(state.robot[0] - state.human[0])) == pytest.approx(50.0, abs=1e-12)


def test_drag_into_an_obstacle_holds_the_human_back():
    # The drag target (100,148) would overlap the box's corner (103,144.5); (100,150) does not.
    box = [(103, 130, 20, 14.5)]
    state, reward, term, _, info = play(game((100, 150), (100, 100), box), RIGHT, UP)
    assert_at(state, robot=(100, 150), human=(100, 100))
    assert info["human_held"] and not info["dragged"] and not info["robot_bumped"] and not term
    assert reward == pytest.approx(STEP)


def test_a_robot_left_on_the_leash_circle_by_rounding_keeps_its_own_move():
    # After a drag the robot sits at 50 +- 1e-14 from the human. That is a taut leash, not a walk
    # away: with the human staying, the robot's move toward it must be executed, not a 1e-14 "drag".
    angles = np.random.default_rng(0).uniform(0, 2 * np.pi, 2000)
    human = np.array([200.0, 150.0])
    for angle in angles:
        robot = human + 50.0 * np.array([np.cos(angle), np.sin(angle)])
        toward = (LEFT if robot[0] > human[0] else RIGHT) if abs(np.cos(angle)) > 0.5 else (
            UP if robot[1] > human[1] else DOWN)  # fmt: skip
        state, *_, info = play(game(tuple(robot), tuple(human)), toward, STAY)
        assert not info["dragged"], angle
        assert np.abs(state.robot[0] - robot).max() == pytest.approx(P.step_size), angle


def test_a_human_walking_into_an_obstacle_on_a_taut_leash_still_drags_the_robot():
    # The leash holds on the last step too: |r - h| <= L after every step (DESIGN.md section 2).
    state, _, term, _, info = play(game((150, 100), (100, 100), [(90, 90, 7, 20)]), STAY, LEFT)
    assert term and info["human_collision"] and info["dragged"] and not info["human_held"]
    assert_at(state, robot=(148, 100), human=(98, 100))
    # Where that drag is blocked too, the leash holds the human back; its collision still ends the game.
    boxes = [(90, 90, 7, 20), (138, 102, 5.5, 8)]  # the second touches the drag target (148, 100)
    start = game((150, 100), (100, 100), boxes)
    assert not core.blocked(P, start.robot, start).any()  # the robot itself stands free
    state, _, term, _, info = play(start, STAY, LEFT)
    assert term and info["human_collision"] and info["human_held"] and not info["dragged"]
    assert_at(state, robot=(150, 100), human=(100, 100))


@pytest.mark.parametrize(
    "human, action, obstacles",
    [((100, 100), RIGHT, [(106, 90, 10, 20)]), ((M, 100), LEFT, []), ((100, 300 - M), DOWN, [])],
    ids=["obstacle", "left wall", "bottom wall"],
)
def test_human_collision_terminates(human, action, obstacles):
    state, reward, term, trunc, info = play(game(human, human, obstacles), STAY, action)
    assert term and not trunc and state.done[0]
    assert info["human_collision"] and not info["success"]
    assert reward == pytest.approx(-1.0 + STEP)


def test_success_on_the_goal_radius_boundary():
    # After the step the human is at (102,100): exactly 37.5 from (139.5,100) -> success.
    state, reward, term, trunc, info = play(game((100, 100), (100, 100), goal=(139.5, 100)), STAY, RIGHT)
    assert term and not trunc and info["success"] and not info["human_collision"] and state.done[0]
    assert reward == pytest.approx(1.0 + STEP)
    # A hair farther: not yet.
    state, reward, term, *_ = play(game((100, 100), (100, 100), goal=(139.5001, 100)), STAY, RIGHT)
    assert not term and not state.done[0]
    assert reward == pytest.approx(STEP)


def test_success_counts_the_human_not_the_robot():
    state, _, term, *_ = play(game((140, 100), (100, 100), goal=(150, 100)), STAY, STAY)
    assert not term


def test_truncation_exactly_at_the_step_limit():
    params = replace(P, max_steps=5)
    state = game((100, 100), (100, 100))
    for t in range(1, 6):
        state, reward, term, trunc, _ = play(state, STAY, STAY, params)
        assert state.t[0] == t and not term
        assert trunc == (t == 5) and state.done[0] == (t == 5)


def test_success_on_the_last_step_is_termination_not_truncation():
    state = game((100, 100), (100, 100), goal=(139.5, 100), t=P.max_steps - 1)
    state, _, term, trunc, info = play(state, STAY, RIGHT)
    assert term and not trunc and info["success"]


def test_finished_games_stay_frozen():
    state, *_ = play(game((100, 100), (M, 100)), STAY, LEFT)  # human walks into the wall
    assert state.done[0]
    for robot_action, human_action in [(RIGHT, RIGHT), (DOWN, UP), (LEFT, LEFT)]:
        after, reward, term, trunc, info = play(state, robot_action, human_action)
        assert_at(after, robot=state.robot[0], human=state.human[0])
        assert after.t[0] == state.t[0] and after.done[0]
        assert reward == 0.0 and not term and not trunc
        assert not any(
            info[k] for k in ("success", "human_collision", "robot_bumped", "dragged", "human_held")
        )
        assert info["human_action"] == STAY


def test_games_in_a_batch_do_not_interact():
    scenarios = [
        (game((100, 100), (100, 100)), RIGHT, STAY),
        (game((104, 100), (80, 100), [(110, 90, 20, 20)]), RIGHT, STAY),
        (game((150, 100), (100, 100)), DOWN, LEFT),
        (game((100, 150), (100, 100), [(103, 130, 20, 14.5)]), RIGHT, UP),
        (game((100, 100), (M, 100)), STAY, LEFT),
    ]
    k = max(s.obstacles.shape[1] for s, _, _ in scenarios)

    def pad(s):
        extra = k - s.obstacles.shape[1]
        return replace(
            s,
            obstacles=np.pad(s.obstacles, ((0, 0), (0, extra), (0, 0))),
            obstacle_mask=np.pad(s.obstacle_mask, ((0, 0), (0, extra))),
        )

    padded = [pad(s) for s, _, _ in scenarios]
    batch = replace(
        padded[0],
        **{f: np.concatenate([getattr(s, f) for s in padded]) for f in padded[0].__dataclass_fields__},
    )
    robot_actions = np.array([r for _, r, _ in scenarios])
    human_actions = np.array([h for _, _, h in scenarios])
    together, reward, term, trunc, _ = core.step_with_human(P, batch, robot_actions, human_actions)
    for i, (s, r, h) in enumerate(scenarios):
        alone, reward_i, term_i, trunc_i, _ = play(s, r, h)
        np.testing.assert_array_equal(together.robot[i], alone.robot[0])
        np.testing.assert_array_equal(together.human[i], alone.human[0])
        assert reward[i] == reward_i and term[i] == term_i and trunc[i] == trunc_i
