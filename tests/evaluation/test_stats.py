import math

import numpy as np
import pytest

from guidepipe.evaluation.stats import is_policy_loop, is_stall, paired_difference, wilson_interval


def test_wilson_known_values():
    # 0/10: upper = z^2 / (n + z^2); 5/10: 0.5 -/+ 0.2634 (textbook values).
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert wilson_interval(5, 10) == pytest.approx((0.23659, 0.76341), abs=1e-5)
    assert wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-5)
    low, high = wilson_interval(172, 200)  # the paper's 86% baseline on 200 games
    assert low == pytest.approx(0.8051, abs=1e-3) and high == pytest.approx(0.9011, abs=1e-3)


def test_the_wilson_interval_always_holds_the_rate():
    for n in range(1, 60):
        for successes in range(n + 1):
            low, high = wilson_interval(successes, n)
            assert 0.0 <= low <= successes / n <= high <= 1.0, (successes, n)
    assert wilson_interval(10, 10)[1] == 1.0  # it read 0.9999999999999999, below the rate


def test_paired_difference_matches_hand_computation():
    # 2x2 table: both 36, only a 12, only b 2, neither 0 (n = 50).
    a = np.array([1] * 48 + [0] * 2, dtype=bool)
    b = np.array([1] * 36 + [0] * 12 + [1] * 2, dtype=bool)
    delta, low, high = paired_difference(a, b)
    p1, p2 = 48 / 50, 38 / 50
    l1, u1 = wilson_interval(48, 50)
    l2, u2 = wilson_interval(38, 50)
    phi = (36 * 0 - 12 * 2) / math.sqrt(48 * 2 * 38 * 12)
    assert delta == pytest.approx(0.2)
    assert low == pytest.approx(
        0.2 - math.sqrt((p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2)
    )
    assert high == pytest.approx(
        0.2 + math.sqrt((u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2)
    )
    assert 0 < low < 0.2 < high < 0.4


def test_paired_difference_of_identical_agents_is_zero_and_narrower_than_unpaired():
    rng = np.random.default_rng(0)
    a = rng.random(200) < 0.8
    delta, low, high = paired_difference(a, a)
    assert delta == 0 and low <= 0 <= high
    # Perfect pairing leaves less doubt than two independent samples would.
    b = rng.random(200) < 0.8
    _, low_ind, high_ind = paired_difference(a, b)
    assert high - low < high_ind - low_ind


def test_agents_that_agree_on_every_game_keep_an_interval_whatever_their_success():
    """Newcombe's continuity-corrected correlation: with phi = 1 the width was the Wilson interval's
    asymmetry, zero at 50% and wider at 98% than at 72% (a lookahead that replaced no move)."""
    widths = {}
    for wins in (100, 144, 184, 196):
        a = np.arange(200) < wins
        delta, low, high = paired_difference(a, a)
        assert delta == 0 and low < 0 < high
        widths[wins] = high - low
    assert min(widths.values()) > 0.015
    # by hand at 100 of 200: phi = (100 * 100 - 200 / 2) / 100 ** 2 = 0.99
    low, _ = wilson_interval(100, 200)
    assert widths[100] / 2 == pytest.approx(math.sqrt(2 * (0.5 - low) ** 2 * (1 - 0.99)))


def _walk(points, repeat):
    return np.array([points[i % len(points)] for i in range(repeat)], dtype=float)


def test_loop_detection_on_hand_made_trajectories():
    two_cycle = _walk([(10, 10), (12, 10)], 60)
    three_cycle = _walk([(10, 10), (12, 10), (12, 12)], 60)
    progressing = np.stack([np.arange(60) * 2.0, np.zeros(60)], axis=1)
    slow = np.repeat(progressing[::4], 4, axis=0)  # pauses, but keeps making progress
    standing = np.full((60, 2), 7.0)
    assert is_policy_loop(two_cycle)
    assert is_policy_loop(three_cycle)
    assert not is_policy_loop(progressing)
    assert not is_policy_loop(slow)
    assert not is_policy_loop(standing)
    assert not is_policy_loop(two_cycle[:10])  # too short to judge


def test_a_robot_going_back_and_forth_at_a_wall_is_a_loop_whatever_the_human_does():
    """The robot dithered between three spots against a wall for 35 of 40 steps while the human, on a
    slack leash, took one step: the joint (robot, human) states were a dozen, and the timeout counted
    as neither a loop nor a stall."""
    robot = _walk([(161.4, 299.5), (164.4, 299.5), (167.4, 299.5)], 60)
    robot[-40:-35] = [(150.0 + 3 * i, 290.0) for i in range(5)]  # a few other spots in the window
    assert is_policy_loop(robot) and not is_stall(robot)


def test_a_paused_walk_forward_and_a_drift_within_a_spot_are_no_loops():
    """Counted as loops by visits alone (the review of session 21): a robot creeping forward in runs of
    2, 8, 24 and 6 steps never steps back; 16 steps at one place and 23 a tenth of a unit away are one
    spot, a stall."""
    creeping = np.array(
        [(166.0, y) for y, n in ((198, 2), (196, 8), (194, 24), (192, 6)) for _ in range(n)], float
    )
    assert not is_policy_loop(creeping) and not is_stall(creeping)
    drift = np.array([(166.9, 231.0)] * 17 + [(166.8, 231.1)] * 23)
    assert not is_policy_loop(drift) and is_stall(drift)


def test_a_robot_pinned_on_one_spot_is_a_stall_not_a_loop():
    """The baseline pushing into an obstacle while the human's random steps move about: no action of
    the agent makes a cycle."""
    pinned = np.full((60, 2), 50.0)
    assert not is_policy_loop(pinned)
    assert is_stall(pinned)
    nudged = pinned.copy()
    nudged[-6:-3] = (52.0, 50.0)  # pushed off its spot for three steps, then back: still stuck there
    assert not is_policy_loop(nudged) and is_stall(nudged)
    two_cycle = _walk([(10, 10), (12, 10)], 60)
    assert is_policy_loop(two_cycle) and not is_stall(two_cycle)
    slow = np.repeat(np.stack([np.arange(15) * 2.0, np.zeros(15)], axis=1), 4, axis=0)
    assert not is_stall(slow)  # pauses of 4 steps, then on
    assert not is_stall(pinned[:10])  # too short to judge
