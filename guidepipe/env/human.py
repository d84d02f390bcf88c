"""Human models: the paper's epsilon leash-follower ("human imitation" agent) and its variants.

The human sees only the pull of a taut leash. With probability ``epsilon`` it takes a uniformly
random action; else, if follow steps remain, it repeats its last follow move; else, if the leash
is taut, it steps toward the robot along the dominant axis and keeps going ``follow_steps`` more
steps; else it stands still. Variants hesitate (ignore a taut leash) or pull away from it.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import DOWN, LEFT, N_ACTIONS, RIGHT, STAY, UP, EnvParams, State


def toward(delta: np.ndarray) -> np.ndarray:
    """The action moving along the dominant axis of ``delta`` (B,2); STAY where it is zero."""
    dx, dy = delta[:, 0], delta[:, 1]
    horizontal = np.abs(dx) >= np.abs(dy)
    action = np.where(horizontal, np.where(dx > 0, RIGHT, LEFT), np.where(dy > 0, DOWN, UP))
    return np.where((dx == 0) & (dy == 0), STAY, action)


OPPOSITE = np.array([RIGHT, LEFT, DOWN, UP, STAY])


def human_policy(
    params: EnvParams, state: State, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Returns (action, follow_left, follow_action) for every game; always draws 3 numbers per game."""
    hp = params.human
    n = state.batch_size
    u_random = rng.random(n)
    random_action = rng.integers(0, N_ACTIONS, n)
    u_variant = rng.random(n)

    rel = state.robot - state.human
    taut = rel[:, 0] * rel[:, 0] + rel[:, 1] * rel[:, 1] >= params.taut_length**2
    pull = toward(rel)
    if hp.pull_away > 0:  # (np.take: fancy indexing is several times slower at batch 4096)
        pull = np.where(u_variant < hp.pull_away, np.take(OPPOSITE, pull), pull)
    # The variant draw's top end decides hesitation, its bottom end pulling away.
    respond = taut & (u_variant < 1.0 - hp.hesitate)

    is_random = u_random < hp.epsilon
    following = state.follow_left > 0
    start_follow = ~is_random & ~following & respond
    action = np.where(
        is_random,
        random_action,
        np.where(following, state.follow_action, np.where(start_follow, pull, STAY)),
    )
    follow_left = np.where(
        is_random,
        state.follow_left,
        np.where(following, state.follow_left - 1, np.where(start_follow, hp.follow_steps, 0)),
    )
    follow_action = np.where(start_follow, pull, state.follow_action)
    return action, follow_left, follow_action


def leash_move(params: EnvParams, state: State) -> np.ndarray:
    """The human model's move without its random part: keep following, else answer a taut leash."""
    rel = state.robot - state.human
    taut = np.einsum("ij,ij->i", rel, rel) >= params.taut_length**2
    return np.where(state.follow_left > 0, state.follow_action, np.where(taut, toward(rel), STAY))


# Why a human walked into an obstacle (``step``'s info["collision_cause"]); 0: no collision.
NO_COLLISION, RANDOM_STEP, FOLLOW_RUN, PULL = 0, 1, 2, 3
COLLISION_CAUSES = {RANDOM_STEP: "random_step", FOLLOW_RUN: "follow_run", PULL: "pull"}


def collision_cause(
    params: EnvParams, before: State, human_action: np.ndarray, collided: np.ndarray
) -> np.ndarray:
    """(B,) int8 cause of each collision: a step the leash does not explain (the model's random
    part), the rest of a follow run already under way, or the first step of a new pull, toward the
    robot or, for a human that pulls away (``human.pull_away``), away from it (that step was counted
    as random; a random step that happens to point away is counted as a pull there)."""
    cause = np.zeros(collided.shape, dtype=np.int8)
    rows = np.flatnonzero(collided)
    if rows.size:  # collisions are rare: most steps skip this
        explained = leash_move(params, before)[rows]
        following = before.follow_left[rows] > 0
        answers = human_action[rows] == explained
        if params.human.pull_away > 0:
            pulled = explained != STAY  # a taut leash's pull (explained is STAY when slack)
            answers |= ~following & pulled & (human_action[rows] == np.take(OPPOSITE, explained))
        cause[rows] = np.where(~answers, RANDOM_STEP, np.where(following, FOLLOW_RUN, PULL))
    return cause
