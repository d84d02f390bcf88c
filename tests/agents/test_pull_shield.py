"""The pull shield (agent.pull_shield): learned agents do not play robot moves whose taut leash starts
an unsafe follow run, unless every move does; the policy's other moves keep their proportions."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import torch

from guidepipe.agents.learned import LearnedAgent
from guidepipe.agents.pull_shield import shield, unsafe_moves
from guidepipe.algos.networks import make_policy
from guidepipe.config import ReprConfig
from guidepipe.env.params import LEFT, RIGHT, STAY, EnvParams
from guidepipe.representations import build, pull_safety
from guidepipe.representations.sampling import random_states

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "representations"))
from test_route import _state  # noqa: E402

PARAMS = EnvParams(goal_radius=12.5)


def test_shield_zeroes_the_unsafe_moves_and_renormalises_the_rest():
    probs = np.array([[0.1, 0.4, 0.2, 0.2, 0.1], [0.1, 0.4, 0.2, 0.2, 0.1]])
    unsafe = np.array([[False, True, False, False, False], [False] * 5])
    np.testing.assert_allclose(shield(probs, unsafe), [[1 / 6, 0.0, 2 / 6, 2 / 6, 1 / 6], probs[1]])


def test_a_row_whose_whole_mass_is_on_unsafe_moves_is_kept():
    probs = np.array([[0.0, 1.0, 0.0, 0.0, 0.0]])  # the other moves underflowed to zero
    unsafe = np.array([[False, True, False, False, False]])
    np.testing.assert_array_equal(shield(probs, unsafe), probs)


def test_the_move_that_pulls_the_human_into_an_obstacle_is_taken_out():
    block = (100.0 + PARAMS.radius + 8.0, 100.0, 40.0, 100.0)  # 8 units right of the human's disc
    state = _state((100.0 + PARAMS.leash - 1.0, 150.0), (100.0, 150.0), (300.0, 150.0), [block])
    unsafe = unsafe_moves(PARAMS, state)[0]
    assert unsafe[RIGHT] and not unsafe[LEFT] and not unsafe[STAY]
    np.testing.assert_array_equal(unsafe, pull_safety.pull_safety(PARAMS, state)[0, 4:] > 0.5)


def test_where_every_move_is_unsafe_none_is_taken_out():
    # The goal lies down-left and the robot a leash away up-right: every move, staying put included,
    # keeps the leash taut along an axis whose run leads away from the goal.
    state = _state((236.0, 187.0), (200.0, 150.0), (50.0, 50.0))
    assert (pull_safety.pull_safety(PARAMS, state)[0, 4:] > 0.5).all()
    assert not unsafe_moves(PARAMS, state).any()
    probs = np.array([[0.1, 0.4, 0.2, 0.2, 0.1]])
    np.testing.assert_array_equal(shield(probs, unsafe_moves(PARAMS, state)), probs)


def _agents(seed: int = 0) -> tuple[LearnedAgent, LearnedAgent]:
    rep = build(ReprConfig(name="lidar", route=True, pull_safety=True), PARAMS)
    torch.manual_seed(seed)
    policy = make_policy(rep.shape, [16])
    plain = LearnedAgent(policy, rep, seed=seed)
    shielded = LearnedAgent(policy, rep, seed=seed, shield_params=PARAMS)
    return plain, shielded


def test_a_shielded_agent_never_plays_an_unsafe_move_and_keeps_the_policy_elsewhere():
    plain, shielded = _agents()
    states = random_states(PARAMS, 600, n_obstacles=3, seed=5)
    unsafe = unsafe_moves(PARAMS, states)
    assert unsafe.any(axis=1).mean() > 0.01  # there is something to shield
    shielded.reset(states)
    moves = shielded.act(states)
    assert not unsafe[np.arange(len(moves)), moves].any()
    free = ~unsafe.any(axis=1)
    np.testing.assert_array_equal(shielded.probabilities(states)[free], plain.probabilities(states)[free])
    shielded.greedy = True
    greedy = shielded.act(states)
    assert not unsafe[np.arange(len(greedy)), greedy].any()


def test_evaluate_with_the_shield_is_addressed_apart_and_says_so(compose_cfg, tmp_path):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "evaluation"))
    from test_evaluate_stage import _trained_bc

    from guidepipe.stages import evaluate
    from guidepipe.stages.evaluate_cache import cache_dir, checkpoint_shas
    from guidepipe.tracking import NullTracker

    trained, _ = _trained_bc(compose_cfg)
    plays = (*trained, "agent.agents=[bc]", "evaluate.suites=[1]", "evaluate.games=8", "evaluate.gifs=0")
    off = compose_cfg(*plays, stage="evaluate")
    on = compose_cfg(*plays, "agent.pull_shield=true", stage="evaluate")
    from guidepipe.evaluation.agents import build_agents
    from guidepipe.stages.evaluate import env_params

    params = env_params(on.env, on.human)
    assert build_agents(on, params)["bc"].shield_params == params  # the env's rules, as played
    assert build_agents(off, params)["bc"].shield_params is None
    names = dict.fromkeys(["bc"])
    assert cache_dir(on, names, checkpoint_shas(on, names)) != cache_dir(
        off, names, checkpoint_shas(off, names)
    )
    evaluate.run(on, NullTracker(), out_dir=tmp_path / "on")
    results = json.loads((tmp_path / "on" / "results.json").read_text())
    assert results["rows"][0]["agent"] == "bc" and results["rows"][0]["games"] == 8
    assert results["agent_settings"]["pull_shield"] is True
    evaluate.run(on, NullTracker(), out_dir=tmp_path / "again")  # reused from the cache: says so too
    again = json.loads((tmp_path / "again" / "results.json").read_text())
    assert again["agent_settings"] == results["agent_settings"] and again["rows"] == results["rows"]
