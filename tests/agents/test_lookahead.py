"""Lookahead at inference: shared draws, simulated collision rates, and the veto on a hand-made map.

The veto map: the human at (100, 150) with an obstacle just to its right (x 106-120, y 140-152, below
the leash line), the robot down-right at 48.5 (leash 50, taut from 49.5). A robot move RIGHT or
DOWN makes the leash taut, so at the next step the human steps RIGHT into the obstacle; LEFT, UP
or STAY keeps it slack and the human (no random moves here) stands still. The progress search is
checked on an open map, where only a held move tightens the leash of a policy that stays put.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from guidepipe.agents.learned import LearnedAgent
from guidepipe.agents.lookahead import COLLISION_COST, LookaheadAgent, SharedDraws, split_name
from guidepipe.config import ReprConfig
from guidepipe.env.core import reset
from guidepipe.env.params import DOWN, LEFT, RIGHT, STAY, UP, EnvParams, HumanParams
from guidepipe.errors import GuidepipeError
from guidepipe.representations import build

PARAMS = EnvParams(human=HumanParams(epsilon=0.0))


class PrefersRight(torch.nn.Module):
    """A policy that walks RIGHT (probability ~0.96 after sharpening at T=1) whatever it sees."""

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        logits = torch.zeros(len(obs), 5)
        logits[:, RIGHT] = 5.0
        return logits


class PrefersStay(torch.nn.Module):
    """A policy that stays put (probability ~0.96) whatever it sees."""

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        logits = torch.zeros(len(obs), 5)
        logits[:, STAY] = 5.0
        return logits


def _state(games: int = 1):
    start = np.tile([[100.0, 150.0]], (games, 1))
    goal = np.tile([[350.0, 250.0]], (games, 1))
    obstacles = np.tile([[[106.0, 140.0, 14.0, 12.0]]], (games, 1, 1))
    state = reset(start, goal, obstacles, np.ones((games, 1), dtype=bool))
    state.robot[:] = [100.0 + 38.8, 150.0 + 29.1]  # 48.5 from the human, along (0.8, 0.6)
    return state


def _agent(horizon: int, seed: int = 0, search: str = "veto", policy=None, hold: int = 0) -> LookaheadAgent:
    rep = build(ReprConfig(name="world"), PARAMS)
    learned = LearnedAgent(policy or PrefersRight(), rep, greedy=False, seed=seed)
    return LookaheadAgent(learned, PARAMS, horizon, 3, 0.0, seed, search=search, hold=hold, margin=5.0)


def _open_state():
    """Human at (100, 150), the goal straight right, the robot 40 to its right: the leash slack."""
    state = reset(
        np.array([[100.0, 150.0]]), np.array([[300.0, 150.0]]), np.zeros((1, 1, 4)), np.zeros((1, 1), bool)
    )
    state.robot[:] = [140.0, 150.0]
    return state


def test_shared_draws_repeat_across_the_candidates():
    draws = SharedDraws(np.random.default_rng(0), 5)
    u = draws.random(10)
    k = draws.integers(0, 5, 10)
    col = draws.random((10, 1))
    np.testing.assert_array_equal(u[:2], u[8:])
    np.testing.assert_array_equal(k.reshape(5, 2), np.tile(k[:2], (5, 1)))
    assert col.shape == (10, 1) and np.all(col.reshape(5, 2) == col[:2, 0])


def test_collision_rates_tell_the_pulling_moves_from_the_slack_ones():
    agent = _agent(horizon=2)
    agent.reset(_state())
    rates = agent.collision_rates(_state(), np.array([[LEFT, RIGHT, UP, DOWN, STAY]]))
    np.testing.assert_array_equal(rates, [[0.0, 1.0, 0.0, 1.0, 0.0]])


def test_lookahead_vetoes_the_pull_the_plain_policy_makes():
    games = 200
    plain = LearnedAgent(PrefersRight(), build(ReprConfig(name="world"), PARAMS), greedy=False, seed=0)
    plain.reset(_state(games))
    assert np.mean(plain.act(_state(games)) == RIGHT) > 0.9
    agent = _agent(horizon=2)
    agent.reset(_state(games))
    moves = agent.act(_state(games))
    assert not np.isin(moves, [RIGHT, DOWN]).any()  # every pull into the obstacle vetoed
    assert agent.replaced >= 0.9 * games  # the proposals RIGHT and DOWN, each replaced
    stats = agent.statistics()  # one move per game decided, nearly every one searched and replaced
    assert stats["lookahead_replaced_rate"] == agent.replaced / games
    assert 0.9 <= stats["lookahead_replaced_rate"] <= stats["lookahead_searched_rate"] <= 1.0


def test_lookahead_is_repeatable_and_leaves_safe_moves_alone():
    a, b = _agent(horizon=2, seed=3), _agent(horizon=2, seed=3)
    safe = _state(50)
    safe.robot[:] = [100.0 + 30.0, 150.0 + 20.0]  # far from taut after any one move
    for agent in (a, b):
        agent.reset(safe)
    first, second = a.act(safe), b.act(safe)
    np.testing.assert_array_equal(first, second)
    assert a.replaced == 0 and np.mean(first == RIGHT) > 0.9
    assert a.statistics() == {"lookahead_searched_rate": 0.0, "lookahead_replaced_rate": 0.0}
    assert a.decided == 50


def test_names_and_refusals():
    assert split_name("afbc-256+plan") == ("afbc-256", True) and split_name("bc") == ("bc", False)
    rep = build(ReprConfig(name="world", history=2), PARAMS)
    with pytest.raises(GuidepipeError, match="repr.history=0"):
        LookaheadAgent(LearnedAgent(PrefersRight(), rep), PARAMS, 4, 2, 0.0, 0)


@pytest.mark.parametrize("search", ["veto", "progress"])
def test_both_searches_veto_the_pull_into_the_obstacle(search):
    agent = _agent(horizon=2, search=search, hold=5)
    agent.reset(_state(100))
    assert not np.isin(agent.act(_state(100)), [RIGHT, DOWN]).any()


def test_progress_scores_a_collision_below_standing_still():
    agent = _agent(horizon=2, search="progress")
    agent.reset(_state())
    rates, score = agent.simulate(_state(), np.array([[LEFT, RIGHT, UP, DOWN, STAY]]), progress=True)
    np.testing.assert_array_equal(rates, [[0.0, 1.0, 0.0, 1.0, 0.0]])
    np.testing.assert_array_equal(score, [[0.0, -COLLISION_COST, 0.0, -COLLISION_COST, 0.0]])


def test_a_held_move_is_what_walks_the_human_toward_the_goal():
    every = np.arange(5)[None]
    once = _agent(horizon=12, search="progress", policy=PrefersStay(), hold=0)
    once.reset(_open_state())
    assert np.all(once.simulate(_open_state(), every, progress=True)[1] == 0)  # one step never pulls
    assert once.allowed(_open_state()).all()
    held = _agent(horizon=12, search="progress", policy=PrefersStay(), hold=5)
    held.reset(_open_state())
    score = held.simulate(_open_state(), every[:, :STAY], hold=5, progress=True)[1]
    assert score[0, RIGHT] > 5.0 and np.all(score[0, [LEFT, UP, DOWN]] == 0)  # RIGHT held tightens it
    np.testing.assert_array_equal(held.allowed(_open_state()), [[False, True, False, False, False]])


def test_an_unknown_search_is_refused():
    rep = build(ReprConfig(name="world"), PARAMS)
    with pytest.raises(GuidepipeError, match="agent.plan.search"):
        LookaheadAgent(LearnedAgent(PrefersRight(), rep), PARAMS, 4, 2, 0.0, 0, search="astar")


def test_a_stalled_game_is_searched_and_walked_on():
    """A policy that stays put never proposes a risky move, so only the stall check makes it search:
    after ``stall`` steps without route progress the stalled games play the held RIGHT."""
    from guidepipe.env.core import step

    rep = build(ReprConfig(name="world"), PARAMS)
    games = 50
    start = _open_state()
    state = type(start)(**{k: np.repeat(v, games, axis=0) for k, v in vars(start).items()})
    agents = {
        stall: LookaheadAgent(
            LearnedAgent(PrefersStay(), rep, greedy=False, seed=1), PARAMS, 12, 3, 0.0, 1,
            search="progress", hold=5, margin=5.0, stall=stall, stall_progress=1.0,
        )
        for stall in (0, 3)
    }  # fmt: skip
    rng = np.random.default_rng(0)
    played = {}
    for stall, agent in agents.items():
        s = state
        agent.reset(s)
        for _ in range(3):  # the stall window fills; nothing is risky, nothing is searched
            s, *_ = step(PARAMS, s, agent.act(s), rng)
        assert agent.searched == 0
        not_moved = s.human[:, 0] == 100.0  # no route progress: the leash stayed slack
        played[stall] = (agent.act(s), not_moved)
    moves, stalled = played[3]
    # (a game whose robot stepped back earlier may need longer than the horizon to tighten the leash)
    assert stalled.sum() >= 40 and np.mean(moves[stalled] == RIGHT) >= 0.9
    assert agents[3].searched == stalled.sum()
    moves, _ = played[0]
    assert np.mean(moves == STAY) > 0.8 and agents[0].searched == 0  # stall=0: searched only when risky
