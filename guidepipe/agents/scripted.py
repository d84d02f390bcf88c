"""The scripted guide: stands in for the sighted person when ``collect`` plays two-player games.

At reset it draws each game's skill level from the mixture and plans a distance field per game
(guidepipe.env.planning). Each step it looks up the carrot on the human's path (about
``leash + carrot_ahead`` ahead, in the human's line of sight) and takes the action whose resulting
robot position, simulated with the env's own rules against the human's predictable move, is
closest to the point on the ray toward the carrot at least ``leash + carrot_ahead`` out, so the
taut leash pulls the human along the path. The human answers a taut leash with a run of
1 + follow_steps steps along the dominant axis, so the guide also checks that run: where the
carrot's pull axis would walk the human into an obstacle (or away from the goal), or no robot spot
gives that pull, it heads for a spot pulling along a safe axis, and it never makes the leash taut
along an unsafe axis just before the human decides. Imperfections per skill: reaction pauses
(``self.pausing``: the collect loop makes the human idle too, so both players idle), random wrong
moves and sloppy corner cutting (less clearance, a longer carrot).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from guidepipe.env import planning
from guidepipe.env.core import blocked, step_with_human
from guidepipe.env.human import leash_move, toward
from guidepipe.env.params import DIRECTIONS, N_ACTIONS, STAY, EnvParams, State

SPOT_ANGLES = 36  # candidate robot spots around the human when the carrot's pull does not work
SPOT_WALK_WEIGHT = 0.5  # radians of turn traded against one leash length of robot walk
_SKILL_FIELDS = ("pause_prob", "pause_len", "wrong_move_prob", "clearance", "carrot_ahead")


def _get(skill: Any, key: str) -> Any:
    return skill[key] if isinstance(skill, dict) else getattr(skill, key)


def repeat_state(state: State, k: int) -> State:
    """Every game repeated ``k`` times (game-major), for trying k actions at once."""
    return replace(state, **{f: np.repeat(getattr(state, f), k, axis=0) for f in state.__dataclass_fields__})


def _axis_ok(acceptable: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """acceptable (B,4) looked up at axis moves (B,) or (B,k); STAY is never acceptable."""
    flat = axis.reshape(axis.shape[0], -1)
    ok = np.take_along_axis(acceptable, np.minimum(flat, 3), 1) & (flat != STAY)
    return ok.reshape(axis.shape)


class ScriptedGuide:
    """Carrot-following planner guide with a per-game skill level drawn from a weighted mixture."""

    name = "scripted"

    def __init__(
        self,
        params: EnvParams,
        skills: Sequence[Any],
        seed: int,
        los_width: float | None = None,
        pull_check: bool = True,
        run_margin: float = 1.0,
    ):
        if not skills:
            raise ValueError("ScriptedGuide needs at least one skill level")
        self.params = params
        self.skills = list(skills)
        weights = np.array([float(_get(s, "weight")) for s in self.skills])
        if np.any(weights < 0) or weights.sum() <= 0:
            raise ValueError(f"skill weights must be >= 0 with a positive sum, got {weights.tolist()}")
        self.weights = weights / weights.sum()
        self.table = {k: np.array([float(_get(s, k)) for s in self.skills]) for k in _SKILL_FIELDS}
        self.los_width = params.radius if los_width is None else los_width
        self.pull_check = pull_check
        self.run_margin = run_margin
        self.rng = np.random.default_rng(seed)
        self.skill_index = np.zeros(0, dtype=np.int64)
        self.pausing = np.zeros(0, dtype=bool)
        self.pause_left = np.zeros(0, dtype=np.int64)

    def skill(self, key: str) -> np.ndarray:
        """(B,) this batch's value of one skill field."""
        return self.table[key][self.skill_index]

    def assign_skills(self, n: int) -> np.ndarray:
        """Draw the skill level of ``n`` games from the mixture (by weight); sets ``skill_index``."""
        self.skill_index = self.rng.choice(len(self.skills), size=n, p=self.weights)
        return self.skill_index

    def reset(self, state: State) -> None:
        """Draw each game's skill level and plan its distance field."""
        n = state.batch_size
        self.assign_skills(n)
        self.pausing = np.zeros(n, dtype=bool)
        self.pause_left = np.zeros(n, dtype=np.int64)
        self.tightening = np.zeros(n, dtype=bool)
        self.fields = planning.plan_batch(
            self.params,
            state.human,
            state.goal,
            state.obstacles,
            state.obstacle_mask,
            self.skill("clearance"),
        )

    def pull_options(self, state: State, human: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Safe pulls from ``human`` (B,2): ((B,4) acceptable, (B,) best axis move or STAY).

        A pull along an axis makes the human walk 1 + follow_steps steps that way; it is acceptable
        when that whole run keeps ``run_margin`` from obstacles and ends closer to the goal.
        """
        gain = planning.follow_run_gains(
            self.params, self.fields, human, state.obstacles, state.obstacle_mask, self.run_margin
        )
        acceptable = gain > 0
        best = np.where(acceptable.any(axis=1), np.argmax(gain, axis=1), STAY)
        return acceptable, best

    def target(self, state: State, acceptable: np.ndarray | None = None) -> np.ndarray:
        """(B,2) where the robot heads: on the ray to the carrot, at least ``leash + ahead`` out.

        Where that ray cannot give an acceptable taut pull (its axis is unsafe, or the spot at
        leash length is blocked or out of sight), head for the best spot that can (``pull_spot``).
        """
        p, ahead = self.params, self.skill("carrot_ahead")
        c = planning.carrot(
            p,
            self.fields,
            state.human,
            state.goal,
            state.obstacles,
            state.obstacle_mask,
            ahead,
            self.los_width,
        )
        rel = c - state.human
        norm = np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
        aim = state.human + rel * (np.maximum(norm, p.leash + ahead) / norm)[:, None]
        if acceptable is None:
            return aim
        spot = state.human + rel * (p.leash / norm)[:, None]
        ok = _axis_ok(acceptable, toward(rel)) & self._spot_free(state, spot)
        alt, found = self.pull_spot(state, rel, acceptable)
        return np.where((~ok & found)[:, None], alt, aim)

    def _spot_free(self, state: State, spot: np.ndarray) -> np.ndarray:
        """Robot disc free at ``spot`` and the leash from the human to it clear."""
        return ~blocked(self.params, spot, state) & planning.visible(
            state.human, spot, state.obstacles, state.obstacle_mask
        )

    def pull_spot(
        self, state: State, rel: np.ndarray, acceptable: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """((B,2) spot, (B,) found): a free robot spot at leash length pulling along an acceptable
        axis, turned least from the carrot direction ``rel`` and near the robot (easy to reach)."""
        n, m, p = state.batch_size, SPOT_ANGLES, self.params
        theta = np.linspace(-np.pi, np.pi, m, endpoint=False)
        unit = np.stack([np.cos(theta), np.sin(theta)], axis=1)  # (M,2)
        spots = state.human[:, None, :] + p.leash * unit[None]  # (B,M,2)
        flat = spots.reshape(-1, 2)
        rep = repeat_state(state, m)
        free = (
            ~blocked(p, flat, rep) & planning.visible(rep.human, flat, rep.obstacles, rep.obstacle_mask)
        ).reshape(n, m)
        axis = toward(np.broadcast_to(unit, (n, m, 2)).reshape(-1, 2)).reshape(n, m)
        ok = free & np.take_along_axis(acceptable, np.minimum(axis, 3), 1)
        turn = np.arccos(
            np.clip(unit @ (rel / np.maximum(np.linalg.norm(rel, axis=1, keepdims=True), 1e-9)).T, -1, 1)
        ).T
        walk = np.linalg.norm(spots - state.robot[:, None, :], axis=2) / p.leash
        score = np.where(ok, turn + SPOT_WALK_WEIGHT * walk, np.inf)
        best = np.argmin(score, axis=1)
        return spots[np.arange(n), best], ok.any(axis=1)

    def planned_action(self, state: State) -> np.ndarray:
        """(B,) the move bringing the robot closest to its target without a bump (STAY if none helps).

        Moves are simulated with the env's rules against the human's predictable move; where the
        human will answer a taut leash next step, a pull along an unacceptable axis is avoided.
        """
        n, p, k = state.batch_size, self.params, N_ACTIONS
        pred = leash_move(p, state)  # the human's move without its random part
        acceptable = best = None
        if self.pull_check:
            acceptable, best = self.pull_options(state, state.human + p.step_size * DIRECTIONS[pred])
        goal = self.target(state, acceptable)
        after, _, _, _, info = step_with_human(
            p, repeat_state(state, k), np.tile(np.arange(k), n), np.repeat(pred, k)
        )
        gap = np.linalg.norm(after.robot - np.repeat(goal, k, axis=0), axis=1).reshape(n, k)
        gap = np.where(info["robot_bumped"].reshape(n, k), np.inf, gap)
        if self.pull_check:
            rel = after.robot - after.human
            taut = np.einsum("ij,ij->i", rel, rel) >= p.taut_length**2
            axis = toward(rel).reshape(n, k)
            unsafe = ~_axis_ok(acceptable, axis)
            deciding = (state.follow_left <= 1)[:, None] & (best != STAY)[:, None]
            gap = gap + 1000.0 * (deciding & taut.reshape(n, k) & unsafe)
        gap[:, STAY] -= 1e-6  # wait rather than shuffle when no move helps
        action = np.argmin(gap, axis=1)
        if self.pull_check:
            action = self._tighten(state, pred, action, after, info["robot_bumped"], acceptable)
        return action

    def _tighten(self, state, pred, action, after, bumped, acceptable) -> np.ndarray:
        """Where the guide would wait on a slack leash with the human idle (its target is out of
        reach), take the move that tightens the leash most along an acceptable pull axis instead."""
        n, p, k = state.batch_size, self.params, N_ACTIONS
        rel0 = state.robot - state.human
        slack = np.einsum("ij,ij->i", rel0, rel0) < p.taut_length**2
        # Keep tightening once started: the target's pull would just bring the robot back.
        stuck = ((action == STAY) | self.tightening) & (pred == STAY) & slack
        rel = after.robot - after.human
        length = np.linalg.norm(rel, axis=1).reshape(n, k)
        axis = toward(rel).reshape(n, k)
        ok = (axis != STAY) & np.take_along_axis(acceptable, np.minimum(axis, 3), 1)
        ok &= ~bumped.reshape(n, k) & (length > np.linalg.norm(rel0, axis=1)[:, None] + 1e-9)
        score = np.where(ok, length, -np.inf)
        self.tightening = stuck & ok.any(axis=1)
        return np.where(self.tightening, np.argmax(score, axis=1), action)

    def act(self, state: State) -> np.ndarray:
        """(B,) actions; sets ``self.pausing`` for the frames where the guide (and the human) idle."""
        n = state.batch_size
        # Fixed draws per step whatever the state, so the same seed gives the same actions.
        u_pause = self.rng.random(n)
        lengths = self.rng.geometric(1.0 / np.maximum(self.skill("pause_len"), 1.0))
        u_wrong = self.rng.random(n)
        wrong = self.rng.integers(0, N_ACTIONS - 1, n)

        active = ~state.done
        start = active & (self.pause_left == 0) & (u_pause < self.skill("pause_prob"))
        self.pause_left = np.where(start, lengths, self.pause_left)
        self.pausing = active & (self.pause_left > 0)
        self.pause_left = np.maximum(self.pause_left - self.pausing, 0)

        action = self.planned_action(state)
        action = np.where(u_wrong < self.skill("wrong_move_prob"), wrong, action)
        return np.where(self.pausing | ~active, STAY, action).astype(np.int64)
