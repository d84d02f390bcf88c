"""Lookahead at inference (agents named ``bc+plan``, ``afbc-256+plan``): a learned policy whose
first moves are vetoed when simulated games say they walk the human into an obstacle.

The learned policies lose most of their games where the demonstrator detoured: they take the short
way through a narrow gap or along an edge, and the leash drags the human, mid follow-run, into the
corner (docs/results.md, "The ceiling of imitation"). A veto that looks ahead catches that before it happens.
Each step the policy proposes a move (sampled from ``pi^(1/T)``, as the plain agent does); the
planner plays ``rollouts`` simulated continuations of ``horizon`` steps after it, the human drawn
from the env's human model with the planner's own generator (never the game's), the robot from the
same policy. If the proposal's simulated collision rate is at most ``tolerance`` it is played.
Otherwise every move is simulated on common random numbers (the m-th continuation of each move sees
the same human draws) and, with ``search="veto"``, the policy is sampled again among the moves whose
collision rate is within ``tolerance`` of the safest one. Drawing the proposal first is rejection
sampling: the move played follows the policy restricted to the allowed moves, while the other moves
are simulated only when the proposal looks unsafe.

With ``search="progress"`` (the default) the risky proposal's replacement is chosen by what the
simulated games achieve, not only by how safe they are: each candidate's score is the human's progress
along the route (the route hint's distance field) over the horizon, all of it when the goal is
reached, ``COLLISION_COST`` when the human collides. Besides every move followed by the policy, each
axis move is also tried held for ``hold`` steps before the policy takes over: where the policy keeps
dragging the human into an obstacle's corner, every continuation by the policy fails, and a held move
is what walks the human around it. Moves scoring within ``margin`` of the best are sampled by the
policy (the default 0: the best move, the policy breaking ties). ``search="veto"`` keeps only the
collision rates (the first version; docs/results.md compares them).

A game where the policy dithers proposes nothing risky and so is never searched; with ``stall`` > 0
(progress search only) a game whose human made less than ``stall_progress`` route units of progress
over the last ``stall`` steps is searched too, whatever its proposal.

What it assumes: the robot knows the rules (leash, moves, obstacles: it sees everything) and a
model of the human, ``human_params`` (evaluate passes the env's own; docs/results.md measures a mismatch).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from guidepipe.agents.learned import LearnedAgent, _sample, sharpen
from guidepipe.config import PLAN_SEARCHES as SEARCHES
from guidepipe.config import PlanConfig
from guidepipe.env.core import step
from guidepipe.env.params import N_ACTIONS, STAY, EnvParams, State
from guidepipe.errors import GuidepipeError
from guidepipe.representations import route
from guidepipe.stages.variants import PLAN_SUFFIX as SUFFIX
from guidepipe.stages.variants import split_name

__all__ = ["COLLISION_COST", "SEARCHES", "LookaheadAgent", "SharedDraws", "split_name"]

# Route units a simulated collision scores: far below the progress a horizon can make (a few dozen
# units either way), so a safer move nearly always wins and progress mostly ranks equally safe ones.
COLLISION_COST = 200.0
# Route units lost when a continuation ends where the route field has no distance (a rare lattice
# point cut off from the goal): counted as a setback of about a leash.
SETBACK = 50.0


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
        search: str = PlanConfig.search,
        hold: int = PlanConfig.hold,
        margin: float = PlanConfig.margin,
        stall: int = PlanConfig.stall,
        stall_progress: float = PlanConfig.stall_progress,
    ) -> None:
        if search not in SEARCHES:
            raise GuidepipeError(f"agent.plan.search={search!r} is not one of {', '.join(SEARCHES)}.")
        if agent.past.history:
            raise GuidepipeError(
                f"agent '{agent.name}{SUFFIX}': lookahead needs a policy without repr.history (its simulated "
                "games have no motion history to give it); plan with a checkpoint trained with repr.history=0."
            )
        self.agent, self.params = agent, human_params
        self.horizon, self.rollouts, self.tolerance, self.seed = horizon, rollouts, tolerance, seed
        self.search, self.hold, self.margin = search, hold, margin
        self.stall, self.stall_progress = stall, stall_progress
        self.name, self.source = agent.name + SUFFIX, agent.source
        # over the suite since reset: moves decided, moves whose proposal was searched, moves replaced
        self.decided = self.searched = self.replaced = 0

    def reset(self, state: State) -> None:
        self.agent.reset(state)
        self.rng = np.random.default_rng([self.seed, 1])  # not the game's generator: no peeking
        self.decided = self.searched = self.replaced = 0
        self.route_distances: deque[np.ndarray] = deque(maxlen=self.stall + 1)  # the human's, per step

    def statistics(self) -> dict[str, float]:
        """Shares of the moves decided since ``reset``: searched (the proposal looked risky, or the game
        stalled) and replaced (a different move was played); the first is the lookahead's cost, the
        second its reach."""
        n = max(self.decided, 1)
        return {"lookahead_searched_rate": self.searched / n, "lookahead_replaced_rate": self.replaced / n}

    def _policy(self, state: State) -> np.ndarray:
        return sharpen(self.agent.probabilities(state), self.agent.temperature)

    def simulate(
        self, state: State, moves: np.ndarray, hold: int = 1, progress: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """((G, C) collision rate, (G, C) mean route progress, zeros unless ``progress``) of
        ``rollouts`` simulated continuations of the C candidate first moves ``moves`` (G, C) of each
        game of ``state``, each move played ``hold`` steps before the policy takes over; the same
        draws for every candidate, so the candidates differ by the move, not by luck."""
        games, candidates = moves.shape
        m = self.rollouts
        rows = np.tile(np.repeat(np.arange(games), m), candidates)  # candidate-major
        sim = state.take(rows)
        draws = SharedDraws(self.rng, candidates)
        first = np.repeat(moves.T, m, axis=1).reshape(-1)
        collided = np.zeros(len(rows), dtype=bool)
        reached = np.zeros(len(rows), dtype=bool)
        fields = route.fields_for(self.params, sim) if progress else None
        start = fields.distance(sim.human) if fields is not None else None
        for t in range(self.horizon):
            if sim.done.all():
                break
            robot = first if t < hold else _sample(self._policy(sim), draws)
            sim, _, _, _, info = step(self.params, sim, robot, draws)
            collided |= info["human_collision"]
            reached |= info["success"]
        score = np.zeros(len(rows))
        if fields is not None:
            end = fields.distance(sim.human)
            end = np.where(np.isfinite(end), end, start + SETBACK)
            known = np.isfinite(start)
            score = np.where(reached, np.where(known, start, 0.0), np.where(known, start - end, 0.0))
            score = np.where(collided, -COLLISION_COST, score)

        def per_candidate(v: np.ndarray) -> np.ndarray:
            return v.reshape(candidates, games, m).mean(axis=2).T

        return per_candidate(collided.astype(float)), per_candidate(score)

    def collision_rates(self, state: State, moves: np.ndarray) -> np.ndarray:
        """(G, C) share of ``rollouts`` simulated continuations in which the human collides, for
        the C candidate first moves ``moves`` (G, C) of each game of ``state``; common draws across C."""
        return self.simulate(state, moves)[0]

    def allowed(self, state: State) -> np.ndarray:
        """(G, 5) the moves the replacement of a risky proposal may be sampled from."""
        every = np.broadcast_to(np.arange(N_ACTIONS), (state.batch_size, N_ACTIONS))
        if self.search == "veto":
            rates = self.simulate(state, every)[0]
            return rates <= rates.min(axis=1, keepdims=True) + self.tolerance + 1e-9
        score = self.simulate(state, every, progress=True)[1]
        if self.hold > 1:  # each axis move also held (STAY held is STAY followed by the policy's moves)
            held = self.simulate(state, every[:, :STAY], self.hold, progress=True)[1]
            score = np.concatenate([np.maximum(score[:, :STAY], held), score[:, STAY:]], axis=1)
        return score >= score.max(axis=1, keepdims=True) - self.margin - 1e-9

    def stalled(self, state: State) -> np.ndarray:
        """(B,) games whose human made less than ``stall_progress`` route units of progress over the
        last ``stall`` steps: where the policy dithers, the search looks for a way on (progress only)."""
        if self.stall <= 0 or self.search != "progress":
            return np.zeros(state.batch_size, dtype=bool)
        self.route_distances.append(route.fields_for(self.params, state).distance(state.human))
        if len(self.route_distances) <= self.stall:
            return np.zeros(state.batch_size, dtype=bool)
        before, now = self.route_distances[0], self.route_distances[-1]
        with np.errstate(invalid="ignore"):  # inf - inf off the field: not stalled
            return np.isfinite(before) & np.isfinite(now) & (before - now < self.stall_progress)

    def act(self, state: State) -> np.ndarray:
        probs = self._policy(state)
        self.agent.past.push(state)
        moves = _sample(probs, self.agent.rng)
        stalled = self.stalled(state)
        live = np.flatnonzero(~state.done)
        if self.horizon == 0 or live.size == 0:
            return moves
        self.decided += live.size
        sub = state.take(live)
        risky = self.collision_rates(sub, moves[live][:, None])[:, 0] > self.tolerance
        risky |= stalled[live]
        if not risky.any():
            return moves
        rows = live[risky]
        self.searched += rows.size
        safe = self.allowed(state.take(rows))
        restricted = probs[rows] * safe
        total = restricted.sum(axis=1, keepdims=True)
        # the policy gives the allowed moves no weight at all: any of them, uniformly
        restricted = np.where(
            total > 0, restricted / np.maximum(total, 1e-300), safe / safe.sum(1, keepdims=True)
        )
        chosen = _sample(restricted, self.rng)
        self.replaced += int(np.sum(chosen != moves[rows]))
        out = moves.copy()
        out[rows] = chosen
        return out
