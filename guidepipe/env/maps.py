"""Map sampling (obstacles, start, goal) with a solvability check, and the human's lattice.

The human moves ``step_size`` along one axis per step from the start spot, so the places it can
stand form a lattice aligned with the start. A map is solvable when a lattice point within
``goal_radius`` of the goal is connected to the start through lattice points where the human's
disc is free (4-connected). Dragging and leash dynamics are ignored: this is a necessary condition.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from guidepipe.env.params import EnvParams, obstacle_sides

# Draws before a map is declared impossible. Sane settings need a handful (at most 6 in 100 maps
# with 35 obstacles); settings that admit no map (a map smaller than its obstacles or its goal
# radius) would otherwise loop forever, so they fail after about 1.5 s instead.
MAX_DRAWS = 200


class NoSolvableMapError(ValueError):
    """The env parameters admit no solvable map (``sample_map`` gave up after ``MAX_DRAWS`` draws)."""


@dataclass(frozen=True)
class Maps:
    """A batch of games to play: start spot, goal centre, obstacles ``(B,K,4)`` and their mask."""

    start: np.ndarray
    goal: np.ndarray
    obstacles: np.ndarray
    obstacle_mask: np.ndarray

    def __len__(self) -> int:
        return self.start.shape[0]

    def select(self, index: np.ndarray | slice) -> Maps:
        return Maps(self.start[index], self.goal[index], self.obstacles[index], self.obstacle_mask[index])


def lattice(params: EnvParams, origin: np.ndarray, spacing: float | None = None):
    """Lattice points ``(xs, ys)`` aligned with ``origin`` covering the map (1-D coordinate arrays)."""
    spacing = params.step_size if spacing is None else spacing
    xs = origin[0] + spacing * np.arange(
        -np.floor(origin[0] / spacing), np.floor((params.width - origin[0]) / spacing) + 1
    )
    ys = origin[1] + spacing * np.arange(
        -np.floor(origin[1] / spacing), np.floor((params.height - origin[1]) / spacing) + 1
    )
    return xs, ys


def free_lattice(
    params: EnvParams, xs: np.ndarray, ys: np.ndarray, obstacles: np.ndarray, clearance: float = 0.0
) -> np.ndarray:
    """(len(ys), len(xs)) bool: the human's disc (radius + clearance) is free at that point."""
    r = params.radius + clearance
    m = params.wall_margin + clearance
    free = (
        (xs[None, :] >= m)
        & (xs[None, :] <= params.width - m)
        & (ys[:, None] >= m)
        & (ys[:, None] <= params.height - m)
    )
    for x, y, w, h in obstacles:
        dx = np.maximum(np.maximum(x - xs, xs - (x + w)), 0.0)
        dy = np.maximum(np.maximum(y - ys, ys - (y + h)), 0.0)
        free &= dx[None, :] ** 2 + dy[:, None] ** 2 >= r * r
    return free


def is_solvable(params: EnvParams, start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray) -> bool:
    """True if the human can walk from ``start`` to within ``goal_radius`` of ``goal``."""
    xs, ys = lattice(params, start)
    free = free_lattice(params, xs, ys, obstacles)
    labels, _ = ndimage.label(free)
    i, j = int(np.argmin(np.abs(ys - start[1]))), int(np.argmin(np.abs(xs - start[0])))
    if labels[i, j] == 0:
        return False
    near_goal = (xs[None, :] - goal[0]) ** 2 + (ys[:, None] - goal[1]) ** 2 <= params.goal_radius**2
    return bool(np.any(near_goal & (labels == labels[i, j])))


def map_problem(params: EnvParams, start: np.ndarray, goal: np.ndarray, obstacles: np.ndarray) -> str | None:
    """What makes a given map one ``sample_map`` could not draw under ``params`` (words), or None: its
    rules (obstacles on the map with sides within ``obstacle_sides`` (drawn maps have whole units), a free start and a free
    goal farther apart than ``goal_radius``, a free path). The observation spaces are the features'
    range over such maps."""
    if start.shape != (2,) or goal.shape != (2,) or obstacles.ndim != 2 or obstacles.shape[1] != 4:
        return (
            f"start and goal must be (x, y) pairs and obstacles (K, 4) rows of x, y, w, h; got shapes "
            f"{start.shape}, {goal.shape} and {obstacles.shape}"
        )
    if not np.isfinite(np.concatenate([start, goal, obstacles.ravel()])).all():
        return "the map holds a value that is not a finite number"
    low, high = obstacle_sides(params)
    for rect in obstacles.tolist():
        x, y, w, h = rect
        if not (low <= w <= high and low <= h <= high):
            return (
                f"the obstacle {rect} has sides outside {low}..{high} (obstacle_min / obstacle_max; "
                "pass those to the env for other sizes)"
            )
        if x < 0 or y < 0 or x + w > params.width or y + h > params.height:
            return f"the obstacle {rect} is not inside the {params.width:g}x{params.height:g} map"
    if not free_lattice(params, start[:1], start[1:], obstacles)[0, 0]:
        return f"the start {start.tolist()} puts the players' discs inside an obstacle or off the map"
    if not (0 <= goal[0] <= params.width and 0 <= goal[1] <= params.height):
        return f"the goal {goal.tolist()} is off the {params.width:g}x{params.height:g} map"
    if not free_lattice(params, goal[:1], goal[1:], obstacles)[0, 0]:
        return f"the goal {goal.tolist()} puts the human's disc inside an obstacle or off the map"
    if np.hypot(*(goal - start)) <= params.goal_radius:
        return f"the start is within the goal radius ({params.goal_radius:g}) of the goal, so the game is won at once"
    if not is_solvable(params, start, goal, obstacles):
        return "no free path leads the human's disc from the start to the goal"
    return None


def _free_point(params: EnvParams, obstacles: np.ndarray, rng: np.random.Generator) -> np.ndarray | None:
    r = params.radius
    high_x, high_y = int(params.width - r), int(params.height - r)
    if high_x < int(r) or high_y < int(r):  # the disc fits nowhere (and rng.integers would refuse the range)
        return None
    for _ in range(100):
        p = np.array([rng.integers(int(r), high_x + 1), rng.integers(int(r), high_y + 1)], dtype=float)
        if free_lattice(params, p[:1], p[1:], obstacles)[0, 0]:
            return p
    return None


def sample_map(params: EnvParams, n_obstacles: int, rng: np.random.Generator):
    """One solvable map: (start, goal, obstacles (n_obstacles,4)). Integer coordinates, like the recordings.

    Raises NoSolvableMapError when ``MAX_DRAWS`` draws give none (the parameters admit no map).
    """
    low, high = obstacle_sides(params)
    for _ in range(MAX_DRAWS):
        w = rng.integers(low, high + 1, size=n_obstacles)
        h = rng.integers(low, high + 1, size=n_obstacles)
        x = rng.integers(0, np.maximum(int(params.width) - w, 0) + 1)
        y = rng.integers(0, np.maximum(int(params.height) - h, 0) + 1)
        obstacles = np.stack([x, y, w, h], axis=1).astype(float).reshape(n_obstacles, 4)
        start = _free_point(params, obstacles, rng)
        goal = _free_point(params, obstacles, rng)
        if start is None or goal is None:
            continue
        if np.hypot(*(goal - start)) <= params.goal_radius:
            continue
        if is_solvable(params, start, goal, obstacles):
            return start, goal, obstacles
    raise NoSolvableMapError(
        f"no solvable map in {MAX_DRAWS} draws on a {params.width:g}x{params.height:g} map with "
        f"{n_obstacles} obstacle(s) of sides {low}..{high}, player radius {params.radius:g} and goal radius "
        f"{params.goal_radius:g}: no free start and goal farther apart than the goal radius, joined by a free path"
    )


def sample_maps(params: EnvParams, n: int, seed: int, n_obstacles: int | None = None) -> Maps:
    """``n`` solvable maps drawn from ``seed`` alone: the same seed gives the same suite."""
    k = params.n_obstacles if n_obstacles is None else n_obstacles
    rng = np.random.default_rng(seed)
    games = [sample_map(params, k, rng) for _ in range(n)]
    k_pad = max(k, 1)  # keep a (B,K,4) shape even on open maps
    obstacles = np.zeros((n, k_pad, 4))
    mask = np.zeros((n, k_pad), dtype=bool)
    if k:
        obstacles[:, :k] = np.stack([g[2] for g in games])
        mask[:, :k] = True
    return Maps(
        start=np.stack([g[0] for g in games]),
        goal=np.stack([g[1] for g in games]),
        obstacles=obstacles,
        obstacle_mask=mask,
    )


def sample_mixed_maps(params: EnvParams, n: int, seed: int, counts: list[int]) -> Maps:
    """``n`` maps split evenly over obstacle ``counts`` (in order), padded to the largest count."""
    k_pad = max(max(counts), 1)
    parts = []
    for i, k in enumerate(counts):
        size = n // len(counts) + (1 if i < n % len(counts) else 0)
        if size:
            parts.append(sample_maps(params, size, seed=seed * 1000 + i, n_obstacles=k))
    obstacles = np.zeros((n, k_pad, 4))
    mask = np.zeros((n, k_pad), dtype=bool)
    row = 0
    for part in parts:
        k = part.obstacles.shape[1]
        obstacles[row : row + len(part), :k] = part.obstacles
        mask[row : row + len(part), :k] = part.obstacle_mask
        row += len(part)
    return Maps(
        start=np.concatenate([p.start for p in parts]),
        goal=np.concatenate([p.goal for p in parts]),
        obstacles=obstacles,
        obstacle_mask=mask,
    )
