"""Lookahead at inference (agents named ``bc+plan``, ``afbc-256+plan``): a learned policy whose
first moves are vetoed when simulated games say they walk the human into an obstacle.

The learned policies lose most of their games where the demonstrator detoured: they take the short
way through a narrow gap or along an edge, and the leash drags the human, mid follow-run, into the
corner (README, "The ceiling of imitation"). A veto that looks ahead catches that before it happens.
Each step the policy proposes a move (sampled from ``pi^(1/T)``, as the plain agent does); the
planner plays ``rollouts`` simulated continuations of ``horizon`` steps after it, the human drawn
from the env's human model with the planner's own generator (never the game's), the robot from the
same policy. If the proposal's simulated collision rate is at most ``tolerance`` it is played.
Otherwise every move is simulated on common random numbers (the m-th continuation of each move sees
the same human draws) and the policy is sampled again among the moves whose collision rate is within
``tolerance`` of the safest one. Drawing the proposal first is rejection sampling: the move played
follows the policy restricted to the safe moves, while the four other moves are simulated only when
the proposal looks unsafe.

What it assumes: the robot knows the rules (leash, moves, obstacles: it sees everything) and a
model of the human, ``human_params`` (evaluate passes the env's own; README measures a mismatch).
"""

from __future__ import annotations

from dataclasses import fields

import numpy as np

from guidepipe.agents.learned import LearnedAgent, _sample, sharpen
from guidepipe.env.core import step
from guidepipe.env.params import N_ACTIONS, EnvParams, State
from guidepipe.errors import GuidepipeError
from guidepipe.stages.variants import PLAN_SUFFIX as SUFFIX
from guidepipe.stages.variants import split_name

__all__ = ["LookaheadAgent", "SharedDraws", "split_name", "take"]


def take(state: State, rows: np.ndarray) -> State:
    """The games ``rows`` of ``state`` (rows may repeat)."""
    return type(state)(**{f.name: getattr(state, f.name)[rows] for f in fields(state)})


class SharedDraws:
    """A generator whose draws repeat ``copies`` times along the batch: the same human and policy
    noise for each candidate move, so their collision rates differ by the move, not by luck."""

    def __init__(self, rng: np.random.Generator, copies: int) -> None:
        self.rng, self.copies = rng, copies

    def random(self, size) -> np.ndarray:
        shape = (size,) if isinstance(size, int) else tuple(size)
        base = self.rng.random((shape[0] // self.copies, *shape[1:]))
        return np.concatenate([base] * self.copies, axis=0)

    def integers(self, low: int, high: int, size: int) -> np.ndarray:
        return np.tile(self.rng.integers(low, high, size // self.copies), self.copies)


class LookaheadAgent:
    """``act`` maps a State batch to (B,) actions: the learned agent's, vetoed by simulated games."""

    def __init__(
        self,
        agent: LearnedAgent,
        human_params: EnvParams,
        horizon: int,
        rollouts: int,
        tolerance: float,
        seed: int,
    ) -> None:
        if agent.past.history:
            raise GuidepipeError(
                f"agent '{agent.name}{SUFFIX}': lookahead needs a policy without repr.history (its simulated "
                "games have no motion history to give it); plan with a checkpoint trained with repr.history=0."
            )
        self.agent, self.params = agent, human_params
        self.horizon, self.rollouts, self.tolerance, self.seed = horizon, rollouts, tolerance, seed
        self.name, self.source = agent.name + SUFFIX, agent.source
        self.vetoed = 0  # moves replaced by a safer one over the suite (for inspection; not in the results)

    def reset(self, state: State) -> None:
        self.agent.reset(state)
        self.rng = np.random.default_rng([self.seed, 1])  # not the game's generator: no peeking
        self.vetoed = 0

    def _policy(self, state: State) -> np.ndarray:
        return sharpen(self.agent.probabilities(state), self.agent.temperature)

    def collision_rates(self, state: State, moves: np.ndarray) -> np.ndarray:
        """(G, C) share of ``rollouts`` simulated continuations in which the human collides, for
        the C candidate first moves ``moves`` (G, C) of each game of ``state``; common draws across C."""
        games, candidates = moves.shape
        m = self.rollouts
        rows = np.tile(np.repeat(np.arange(games), m), candidates)  # candidate-major
        sim = take(state, rows)
        draws = SharedDraws(self.rng, candidates)
        first = np.repeat(moves.T, m, axis=1).reshape(-1)
        collided = np.zeros(len(rows), dtype=bool)
        for t in range(self.horizon):
            if sim.done.all():
                break
            robot = first if t == 0 else _sample(self._policy(sim), draws)
            sim, _, _, _, info = step(self.params, sim, robot, draws)
            collided |= info["human_collision"]
        return collided.reshape(candidates, games, m).mean(axis=2).T

    def act(self, state: State) -> np.ndarray:
        probs = self._policy(state)
        self.agent.past.push(state)
        moves = _sample(probs, self.agent.rng)
        live = np.flatnonzero(~state.done)
        if self.horizon == 0 or live.size == 0:
            return moves
        sub = take(state, live)
        risky = self.collision_rates(sub, moves[live][:, None])[:, 0] > self.tolerance
        if not risky.any():
            return moves
        rows = live[risky]
        every = np.broadcast_to(np.arange(N_ACTIONS), (len(rows), N_ACTIONS))
        rates = self.collision_rates(take(state, rows), every)
        safe = rates <= rates.min(axis=1, keepdims=True) + self.tolerance + 1e-9
        restricted = probs[rows] * safe
        total = restricted.sum(axis=1, keepdims=True)
        # the policy gives the safe moves no weight at all: take the safest it likes most
        restricted = np.where(
            total > 0, restricted / np.maximum(total, 1e-300), safe / safe.sum(1, keepdims=True)
        )
        chosen = _sample(restricted, self.rng)
        self.vetoed += int(np.sum(chosen != moves[rows]))
        out = moves.copy()
        out[rows] = chosen
        return out
