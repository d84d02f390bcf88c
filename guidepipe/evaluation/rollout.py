"""Batched rollouts: any batched policy plays a whole suite of games in lock step.

A suite is built from a fixed seed (maps) and a second fixed seed (the human's noise), so every
agent faces identical games with identical human randomness: the simulator draws the same
numbers each step whatever the state (see ``env.core.step``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from guidepipe.env.core import reset, step
from guidepipe.env.maps import Maps, sample_maps
from guidepipe.env.params import EnvParams, State


@dataclass(frozen=True)
class Suite:
    name: str
    params: EnvParams
    maps: Maps
    noise_seed: int


@dataclass
class Rollout:
    """Outcome of every game of a suite, plus the trajectories (T+1, B, 2) for loops and GIFs."""

    success: np.ndarray
    human_collision: np.ndarray
    collision_cause: np.ndarray  # (B,) int8, guidepipe.env.human.COLLISION_CAUSES; 0: none
    timeout: np.ndarray
    steps: np.ndarray
    bumps: np.ndarray
    ret: np.ndarray
    robot: np.ndarray
    human: np.ndarray


def make_suite(params: EnvParams, n_obstacles: int, games: int, seed: int) -> Suite:
    """Suite ``k obstacles`` from ``seed``: maps from one stream, human noise from another."""
    maps = sample_maps(params, games, seed=seed * 1000 + n_obstacles, n_obstacles=n_obstacles)
    return Suite(f"{n_obstacles}-obs", params, maps, noise_seed=seed * 1000 + 500 + n_obstacles)


def play(agent, suite: Suite, on_step: Callable[[State], None] | None = None) -> Rollout:
    """Play every game of ``suite`` with ``agent`` (reset(state), act(state) -> (B,) actions);
    ``on_step(state)`` after every step (a progress display)."""
    m = suite.maps
    state = reset(m.start, m.goal, m.obstacles, m.obstacle_mask)
    rng = np.random.default_rng(suite.noise_seed)
    agent.reset(state)
    n = len(m)
    success, collision, timeout = (np.zeros(n, dtype=bool) for _ in range(3))
    cause = np.zeros(n, dtype=np.int8)
    bumps = np.zeros(n, dtype=np.int64)
    ret = np.zeros(n)
    robot, human = [state.robot.copy()], [state.human.copy()]
    while not state.done.all():
        state, reward, _, truncated, info = step(suite.params, state, agent.act(state), rng)
        success |= info["success"]
        collision |= info["human_collision"]
        cause = np.maximum(cause, info["collision_cause"])  # set once, at the game's last step
        timeout |= truncated
        bumps += info["robot_bumped"]
        ret += reward
        robot.append(state.robot.copy())
        human.append(state.human.copy())
        if on_step is not None:
            on_step(state)
    return Rollout(
        success, collision, cause, timeout, state.t.copy(), bumps, ret, np.stack(robot), np.stack(human)
    )
