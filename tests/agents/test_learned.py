"""The learned agent's action choice: temperature sharpening, refusals."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from guidepipe.agents.learned import LearnedAgent, _sample, sharpen
from guidepipe.algos.networks import make_policy
from guidepipe.config import ReprConfig
from guidepipe.env.params import EnvParams
from guidepipe.errors import GuidepipeError
from guidepipe.representations import build


def test_sharpen_is_the_renormalised_power():
    probs = np.array([[0.5, 0.3, 0.1, 0.1, 0.0]])
    np.testing.assert_allclose(sharpen(probs, 0.5), [[0.25, 0.09, 0.01, 0.01, 0.0]] / np.float64(0.36))
    np.testing.assert_array_equal(sharpen(probs, 1.0), probs)
    assert sharpen(probs, 0.01).argmax() == 0 and sharpen(probs, 0.01)[0, 0] > 0.999


def test_lower_temperature_samples_the_mode_more_often():
    probs = np.tile([[0.4, 0.3, 0.1, 0.1, 0.1]], (20000, 1))
    rng = np.random.default_rng(0)
    plain = np.mean(_sample(probs, rng) == 0)
    sharp = np.mean(_sample(sharpen(probs, 0.5), rng) == 0)
    assert abs(plain - 0.4) < 0.02 and abs(sharp - 0.16 / 0.28) < 0.02


def test_temperature_must_be_positive():
    params = EnvParams()
    rep = build(ReprConfig(name="world"), params)
    with pytest.raises(GuidepipeError, match="agent.temperature=0"):
        LearnedAgent(make_policy(rep.shape, [8]), rep, temperature=0.0)


def test_the_python_defaults_play_as_evaluate_does():
    import inspect

    from omegaconf import OmegaConf

    from guidepipe.config import AgentConfig

    yaml = OmegaConf.load(Path(__file__).resolve().parents[2] / "conf" / "agent" / "default.yaml")
    for signature in (inspect.signature(LearnedAgent), inspect.signature(LearnedAgent.from_checkpoint)):
        assert signature.parameters["greedy"].default is yaml.greedy is AgentConfig.greedy
        assert signature.parameters["temperature"].default == yaml.temperature == AgentConfig.temperature
    shield = inspect.signature(LearnedAgent.from_checkpoint).parameters["pull_shield"].default
    assert shield is yaml.pull_shield is AgentConfig.pull_shield is False
    assert inspect.signature(LearnedAgent).parameters["shield_params"].default is None


@pytest.mark.parametrize("history", [0, 2])
def test_finished_games_get_no_features_and_the_live_ones_the_same_numbers(history, monkeypatch):
    """Features are computed for live games only (a suite's last steps are mostly finished games);
    the network still sees the whole batch, so a live game's probabilities do not change."""
    import torch

    from guidepipe.representations.sampling import random_states

    params = EnvParams()
    rep = build(ReprConfig(name="lidar", route=True, history=history), params)
    torch.manual_seed(0)
    agent = LearnedAgent(make_policy(rep.shape, [32]), rep)
    states = random_states(params, 16, n_obstacles=3, seed=1)
    agent.reset(states)
    running = agent.probabilities(states)
    done = np.arange(16) % 3 == 0
    features, sizes = type(rep).__call__, []

    def counted(self, state, past=None):
        sizes.append(state.batch_size)
        return features(self, state, past)

    monkeypatch.setattr(type(rep), "__call__", counted)
    some_done = agent.probabilities(replace(states, done=done))
    assert sizes == [int((~done).sum())]
    np.testing.assert_array_equal(some_done[~done], running[~done])
