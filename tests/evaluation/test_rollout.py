from dataclasses import replace

import numpy as np
import pytest

from guidepipe.agents.baseline import BaselineAgent
from guidepipe.env.params import STAY, EnvParams, HumanParams
from guidepipe.evaluation.metrics import summarize
from guidepipe.evaluation.rollout import make_suite, play


class StayAgent:
    def reset(self, state):
        pass

    def act(self, state):
        return np.full(state.batch_size, STAY)


class Recorder:
    """Wraps an agent and records the human's position sequence seen at every step."""

    def __init__(self, agent):
        self.agent, self.humans = agent, []

    def reset(self, state):
        self.agent.reset(state)

    def act(self, state):
        self.humans.append(state.human.copy())
        return self.agent.act(state)


def test_suites_are_identical_for_every_agent():
    params = EnvParams()
    a, b = make_suite(params, 1, 20, seed=7), make_suite(params, 1, 20, seed=7)
    for field in ("start", "goal", "obstacles", "obstacle_mask"):
        assert np.array_equal(getattr(a.maps, field), getattr(b.maps, field))
    assert a.noise_seed == b.noise_seed
    other = make_suite(params, 1, 20, seed=8)
    assert not np.array_equal(a.maps.goal, other.maps.goal)


def test_two_agents_face_the_same_human_noise():
    # A fully random human (epsilon = 1) walks the same random walk whatever the robot does,
    # as long as no leash pull or collision interferes: compare the first steps of both agents.
    params = replace(EnvParams(max_steps=20), human=HumanParams(epsilon=1.0))
    suite = make_suite(params, 0, 30, seed=3)
    first, second = Recorder(BaselineAgent()), Recorder(StayAgent())
    play(first, suite)
    play(second, suite)
    steps = min(len(first.humans), len(second.humans), 15)
    for t in range(steps):
        assert np.array_equal(first.humans[t], second.humans[t])


def test_play_is_deterministic_and_summarized_with_intervals():
    params = EnvParams()
    suite = make_suite(params, 1, 40, seed=11)
    r1, r2 = play(BaselineAgent(), suite), play(BaselineAgent(), suite)
    assert np.array_equal(r1.success, r2.success) and np.array_equal(r1.robot, r2.robot)
    assert np.all(r1.success | r1.human_collision | r1.timeout)
    row = summarize("baseline", suite.name, r1, None)
    assert row["games"] == 40 and row["successes"] == int(r1.success.sum())
    assert row["success_ci_low"] <= row["success_rate"] <= row["success_ci_high"]
    paired = summarize("stay", suite.name, play(StayAgent(), suite), r1)
    assert paired["diff_ci_low"] <= paired["diff_vs_baseline"] <= paired["diff_ci_high"]


def test_on_step_sees_every_step_and_changes_nothing():
    """evaluate's progress bar hangs on ``on_step``: one call per step, the last when all games are over."""
    suite = make_suite(EnvParams(), 1, 30, seed=5)
    seen = []
    shown = play(BaselineAgent(), suite, lambda state: seen.append(int(state.done.sum())))
    plain = play(BaselineAgent(), suite)
    assert len(seen) == shown.robot.shape[0] - 1 == int(shown.steps.max())
    assert seen == sorted(seen) and seen[-1] == 30
    assert np.array_equal(shown.robot, plain.robot) and np.array_equal(shown.success, plain.success)


def test_an_afbc_row_carries_its_paired_difference_to_bc():
    suite = make_suite(EnvParams(), 1, 40, seed=11)
    baseline, stay = play(BaselineAgent(), suite), play(StayAgent(), suite)
    row = summarize("afbc-256", suite.name, baseline, baseline, bc=stay)
    expected = baseline.success.mean() - stay.success.mean()
    assert row["diff_vs_bc"] == pytest.approx(expected) and expected > 0
    assert row["diff_vs_bc_ci_low"] <= row["diff_vs_bc"] <= row["diff_vs_bc_ci_high"]
    assert summarize("afbc-256", suite.name, stay, None, bc=stay)["diff_vs_bc"] == 0
    assert "diff_vs_bc" not in summarize("bc", suite.name, stay, baseline)


def test_a_lookahead_row_carries_its_paired_difference_to_the_plain_policy():
    suite = make_suite(EnvParams(), 1, 40, seed=11)
    baseline, stay = play(BaselineAgent(), suite), play(StayAgent(), suite)
    row = summarize("bc+plan", suite.name, baseline, None, plain=stay)
    expected = baseline.success.mean() - stay.success.mean()
    assert row["diff_vs_plain"] == pytest.approx(expected) and expected > 0
    assert row["diff_vs_plain_ci_low"] <= row["diff_vs_plain"] <= row["diff_vs_plain_ci_high"]
    assert "diff_vs_plain" not in summarize("bc", suite.name, stay, baseline)


def test_a_row_with_every_comparison_has_exactly_the_results_columns():
    """results.csv's fixed header (RESULTS_COLUMNS) is written out beside summarize: a figure added to
    one and not the other would only show once an evaluation has played all its games."""
    from guidepipe.evaluation.metrics import PAIRED_COLUMNS, ROW_KEYS
    from guidepipe.stages.evaluate import LOOKAHEAD_KEYS, RESULTS_COLUMNS

    suite = make_suite(EnvParams(), 1, 10, seed=11)
    played = play(BaselineAgent(), suite)
    bare = summarize("baseline", suite.name, played, None)
    assert list(bare) == list(ROW_KEYS)
    full = summarize("afbc-256+plan", suite.name, played, played, bc=played, plain=played)
    paired = [key for keys in PAIRED_COLUMNS.values() for key in keys]
    assert list(full) == [*ROW_KEYS, *paired]
    # evaluate adds the suite's obstacle count and, for agents with lookahead, its two rates
    assert list(RESULTS_COLUMNS) == [*ROW_KEYS, "n_obstacles", *paired, *LOOKAHEAD_KEYS]
