"""The leash simulator: parameters, batched state, reset and the pure step function.

Rules (DESIGN.md section 2), applied to every game of the batch at once:
1. The human moves; overlapping an obstacle or leaving the map ends the game (human collision).
2. If the human walked past the leash length, the robot is dragged to its projection on the disc
   of radius ``leash`` around the human. If that spot is blocked, the leash holds the human back.
3. Otherwise the robot moves along its action as far as the leash allows (a move that would
   overshoot stops where the leash becomes taut). A move into an obstacle, out of the map or
   with the leash through an obstacle is rejected: the robot stays and is charged a bump.
4. Success when the human's centre is within ``goal_radius`` of the goal centre.
Finished games are frozen: they keep their state, earn no reward and raise no flags.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from guidepipe.env import geometry
from guidepipe.env.human import collision_cause, human_policy
from guidepipe.env.params import (
    ACTION_NAMES,
    DIRECTIONS,
    DOWN,
    LEFT,
    N_ACTIONS,
    RIGHT,
    STAY,
    UP,
    EnvParams,
    HumanParams,
    RewardWeights,
    State,
)

__all__ = [
    "ACTION_NAMES",
    "DIRECTIONS",
    "DOWN",
    "LEFT",
    "N_ACTIONS",
    "RIGHT",
    "STAY",
    "UP",
    "EnvParams",
    "HumanParams",
    "RewardWeights",
    "State",
    "blocked",
    "reset",
    "step",
    "step_with_human",
]


# How far past the leash length a robot may sit without being dragged: rounding, not a walk away.
LEASH_TOL = 1e-9


def reset(start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray, obstacle_mask: np.ndarray) -> State:
    """Both players on the start spot, as in the recordings."""
    start = np.asarray(start, dtype=np.float64)
    n = start.shape[0]
    return State(
        robot=start.copy(),
        human=start.copy(),
        goal=np.asarray(goal, dtype=np.float64).copy(),
        obstacles=np.asarray(obstacles, dtype=np.float64).copy(),
        obstacle_mask=np.asarray(obstacle_mask, dtype=bool).copy(),
        t=np.zeros(n, dtype=np.int64),
        done=np.zeros(n, dtype=bool),
        follow_left=np.zeros(n, dtype=np.int64),
        follow_action=np.full(n, STAY, dtype=np.int64),
    )


def blocked(params: EnvParams, centre: np.ndarray, state: State) -> np.ndarray:
    """True where a player's disc at ``centre`` overlaps an obstacle or leaves the map."""
    return _blocked(params, centre, geometry.Rects.of(state.obstacles, state.obstacle_mask))


def _blocked(params: EnvParams, centre: np.ndarray, rects: geometry.Rects) -> np.ndarray:
    # The border test uses wall_margin, not the radius: see EnvParams.wall_margin.
    outside = geometry.disc_outside_map(centre, params.wall_margin, params.width, params.height)
    return outside | geometry.disc_hits(centre, params.radius, rects)


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise dot product of (B,2) arrays (3x faster than einsum at this size)."""
    return u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1]


def _leash_travel(params: EnvParams, rel: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Largest s in [0, step] with |rel + s*direction| <= leash (rel = robot - human)."""
    pd = _dot(rel, direction)
    c = _dot(rel, rel) - params.leash**2
    root = -pd + np.sqrt(np.maximum(pd * pd - c, 0.0))
    return np.clip(root, 0.0, params.step_size)


def step_with_human(
    params: EnvParams, state: State, robot_action: np.ndarray, human_action: np.ndarray
) -> tuple[State, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Deterministic step with both players' actions given (the rules, no randomness)."""
    robot_action = np.asarray(robot_action, dtype=np.int64)
    human_action = np.asarray(human_action, dtype=np.int64)
    active = ~state.done
    leash = params.leash
    rects = geometry.Rects.of(state.obstacles, state.obstacle_mask)  # once for every test below

    # 1. Human moves; a collision ends the game where it happened.
    human_try = state.human + params.step_size * np.take(DIRECTIONS, human_action, axis=0)
    human_collision = active & _blocked(params, human_try, rects)

    # 2. Human walked away: drag the robot onto the leash disc, or hold the human back. A robot left on
    # the disc by a drag sits at leash +- rounding: within LEASH_TOL the leash is taut, not walked past
    # (else a human that stays would "drag" it by 1e-14 and its own move would be lost). A human that
    # collided drags it too, or is held back where the drag is blocked (its collision still ends the
    # game): the leash holds on the last step as on every other.
    rel = state.robot - human_try
    dist = np.sqrt(_dot(rel, rel))
    over = active & (dist > leash + LEASH_TOL)
    drag_to = human_try + rel * (leash / np.maximum(dist, geometry.EPS))[:, None]
    held = over.copy()
    rows = np.flatnonzero(over)  # few games per step: test only those
    if rows.size:
        held[rows] = _blocked(params, drag_to[rows], rects.take(rows))
    dragged = over & ~held
    # Finished games are frozen: their human does not move either.
    human_new = np.where((held | state.done)[:, None], state.human, human_try)

    # 3. Robot's own move, stopped where the leash becomes taut.
    own = active & ~over & ~human_collision
    direction = np.take(DIRECTIONS, robot_action, axis=0)
    travel = _leash_travel(params, state.robot - human_new, direction) * (robot_action != STAY)
    robot_try = state.robot + travel[:, None] * direction
    moving = own & (travel > 1e-12)
    rejected = _blocked(params, robot_try, rects) | geometry.segment_hits(robot_try, human_new, rects)
    bumped = moving & rejected
    robot_new = np.where(dragged[:, None], drag_to, state.robot)
    robot_new = np.where((moving & ~rejected)[:, None], robot_try, robot_new)

    # 4. Success and time.
    to_goal = human_new - state.goal
    at_goal = _dot(to_goal, to_goal) <= params.goal_radius**2
    success = active & ~human_collision & at_goal
    terminated = success | human_collision
    t_new = state.t + active
    truncated = active & ~terminated & (t_new >= params.max_steps)

    w = params.rewards
    reward = np.where(
        active,
        w.goal * success + w.human_collision * human_collision + w.robot_collision * bumped + w.step,
        0.0,
    )
    new_state = replace(
        state,
        robot=robot_new,
        human=human_new,
        t=t_new,
        done=state.done | terminated | truncated,
    )
    info = {
        "human_action": np.where(active, human_action, STAY),
        "success": success,
        "human_collision": human_collision,
        "robot_bumped": bumped,
        "dragged": dragged,
        "human_held": held,
    }
    return new_state, reward, terminated, truncated, info


def step(
    params: EnvParams, state: State, robot_action: np.ndarray, rng: np.random.Generator
) -> tuple[State, np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """One step of every game: the human model acts (drawing from ``rng``), then the rules apply.

    The same number of random draws is taken whatever the state, so two agents stepped with
    generators of the same seed face the same human noise (paired evaluation).
    """
    human_action, follow_left, follow_action = human_policy(params, state, rng)
    before = state
    state = replace(
        state,
        follow_left=np.where(state.done, state.follow_left, follow_left),
        follow_action=np.where(state.done, state.follow_action, follow_action),
    )
    new_state, reward, terminated, truncated, info = step_with_human(
        params, state, robot_action, human_action
    )
    info["collision_cause"] = collision_cause(params, before, human_action, info["human_collision"])
    return new_state, reward, terminated, truncated, info
