"""Lookahead at inference: shared draws, simulated collision rates, and the veto on a hand-made map.

The map: the human at (100, 150) with an obstacle just to its right (x 106-120, y 140-152, below
the leash line), the robot down-right at 48.5 (leash 50, taut from 49.5). A robot move RIGHT or
DOWN makes the leash taut, so at the next step the human steps RIGHT into the obstacle; LEFT, UP
or STAY keeps it slack and the human (no random moves here) stands still.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from guidepipe.agents.learned import LearnedAgent
from guidepipe.agents.lookahead import LookaheadAgent, SharedDraws, split_name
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


def _state(games: int = 1):
    start = np.tile([[100.0, 150.0]], (games, 1))
    goal = np.tile([[350.0, 250.0]], (games, 1))
    obstacles = np.tile([[[106.0, 140.0, 14.0, 12.0]]], (games, 1, 1))
    state = reset(start, goal, obstacles, np.ones((games, 1), dtype=bool))
    state.robot[:] = [100.0 + 38.8, 150.0 + 29.1]  # 48.5 from the human, along (0.8, 0.6)
    return state


def _agent(horizon: int, seed: int = 0) -> LookaheadAgent:
    rep = build(ReprConfig(name="world"), PARAMS)
    learned = LearnedAgent(PrefersRight(), rep, greedy=False, seed=seed)
    return LookaheadAgent(learned, PARAMS, horizon=horizon, rollouts=3, tolerance=0.0, seed=seed)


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
    assert agent.vetoed >= 0.9 * games  # the proposals RIGHT and DOWN, each replaced


def test_lookahead_is_repeatable_and_leaves_safe_moves_alone():
    a, b = _agent(horizon=2, seed=3), _agent(horizon=2, seed=3)
    safe = _state(50)
    safe.robot[:] = [100.0 + 30.0, 150.0 + 20.0]  # far from taut after any one move
    for agent in (a, b):
        agent.reset(safe)
    first, second = a.act(safe), b.act(safe)
    np.testing.assert_array_equal(first, second)
    assert a.vetoed == 0 and np.mean(first == RIGHT) > 0.9


def test_names_and_refusals():
    assert split_name("afbc-256+plan") == ("afbc-256", True) and split_name("bc") == ("bc", False)
    rep = build(ReprConfig(name="world", history=2), PARAMS)
    with pytest.raises(GuidepipeError, match="repr.history=0"):
        LookaheadAgent(LearnedAgent(PrefersRight(), rep), PARAMS, 4, 2, 0.0, 0)
