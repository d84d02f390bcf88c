"""Random states for tests and benchmarks (not necessarily reachable in a game).

Obstacles are drawn like ``guidepipe.env.maps.sample_maps`` (integer corners and sides in
``obstacle_min..obstacle_max``, inside the map), the robot where its disc is free, the human
within the leash of the robot, the goal anywhere in the map. No solvability check: this is about
the geometry of the features, not about playable games.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env import geometry
from guidepipe.env.params import EnvParams, State, obstacle_sides
from guidepipe.representations import states_from_arrays


def random_obstacles(params: EnvParams, n: int, k: int, rng: np.random.Generator) -> np.ndarray:
    """(n,k,4) rectangles with integer sides in [obstacle_min, obstacle_max] inside the map."""
    low, high = obstacle_sides(params)
    size = rng.integers(low, high + 1, size=(n, k, 2))
    limit = np.array([params.width, params.height]) - size
    corner = np.floor(rng.uniform(0.0, 1.0, size=(n, k, 2)) * (limit + 1))
    return np.concatenate([corner, size], axis=-1).astype(float)


def random_states(params: EnvParams, n: int, n_obstacles: int, seed: int = 0) -> State:
    """``n`` random states with ``n_obstacles`` obstacles each (all slots real)."""
    rng = np.random.default_rng(seed)
    k = n_obstacles
    rects = random_obstacles(params, n, k, rng)
    mask = np.ones((n, k), dtype=bool)
    robot, human = random_players(params, rects, mask, rng)
    goal = rng.uniform(0.0, 1.0, size=(n, 2)) * [params.width, params.height]
    return states_from_arrays(robot, human, goal, rects, mask)


def random_players(
    params: EnvParams, rects: np.ndarray, mask: np.ndarray, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(n,2) robots where their disc is free of the (n,K,4) ``rects`` and (n,2) humans within the leash."""
    n = rects.shape[0]
    low, high = params.radius, np.array([params.width, params.height]) - params.radius
    robot = rng.uniform(low, high, size=(n, 2))
    for _ in range(50):  # re-draw robots that overlap an obstacle; a few may stay in the densest maps
        bad = geometry.disc_hits_rects(robot, params.radius, rects, mask)
        if not bad.any():
            break
        robot[bad] = rng.uniform(low, high, size=(int(bad.sum()), 2))
    angle = rng.uniform(0.0, 2 * np.pi, size=n)
    dist = params.leash * np.sqrt(rng.uniform(0.0, 1.0, size=n))
    human = robot + dist[:, None] * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    return robot, np.clip(human, low, high)
