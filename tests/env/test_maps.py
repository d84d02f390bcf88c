"""Map sampling: deterministic suites, collision-free starts and goals, solvability."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest

from guidepipe.env import core
from guidepipe.env.maps import Maps, is_solvable, lattice, sample_maps
from guidepipe.env.params import EnvParams

P = EnvParams()
RECORDINGS = EnvParams(goal_radius=12.5, n_obstacles=6)


def as_state(maps: Maps):
    return core.reset(maps.start, maps.goal, maps.obstacles, maps.obstacle_mask)


def reachable_by_simulator(params: EnvParams, start, goal, obstacles) -> bool:
    """Independent check: BFS over the human's 4-neighbour moves, free cells judged by core.blocked."""
    xs, ys = lattice(params, start)
    gx, gy = np.meshgrid(xs, ys)
    points = np.stack([gx.ravel(), gy.ravel()], axis=1)
    n = len(points)
    k = max(len(obstacles), 1)
    rects = np.zeros((n, k, 4))
    rects[:, : len(obstacles)] = obstacles
    mask = np.zeros((n, k), dtype=bool)
    mask[:, : len(obstacles)] = True
    state = core.reset(points, np.zeros((n, 2)), rects, mask)
    free = ~core.blocked(params, points, state).reshape(gx.shape)
    near = ((gx - goal[0]) ** 2 + (gy - goal[1]) ** 2 <= params.goal_radius**2) & free
    i, j = int(np.argmin(np.abs(ys - start[1]))), int(np.argmin(np.abs(xs - start[0])))
    seen = np.zeros_like(free)
    seen[i, j] = True
    queue = deque([(i, j)])
    while queue:
        i, j = queue.popleft()
        if near[i, j]:
            return True
        for a, b in ((i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)):
            if 0 <= a < free.shape[0] and 0 <= b < free.shape[1] and free[a, b] and not seen[a, b]:
                seen[a, b] = True
                queue.append((a, b))
    return False


@pytest.mark.parametrize("k", [0, 1, 6])
def test_same_seed_same_suite_different_seed_different_suite(k):
    a, b, c = sample_maps(P, 20, 5, k), sample_maps(P, 20, 5, k), sample_maps(P, 20, 6, k)
    for field in ("start", "goal", "obstacles", "obstacle_mask"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    assert not np.array_equal(a.start, c.start)


@pytest.mark.parametrize("k", [0, 1, 3, 6])
def test_shapes_and_mask(k):
    maps = sample_maps(P, 12, 0, k)
    assert len(maps) == 12
    assert maps.start.shape == maps.goal.shape == (12, 2)
    assert maps.obstacles.shape == (12, max(k, 1), 4)
    assert maps.obstacle_mask.sum() == 12 * k
    sides = maps.obstacles[maps.obstacle_mask][:, 2:]
    assert np.all((sides >= P.obstacle_min) & (sides <= P.obstacle_max))
    corners = maps.obstacles[maps.obstacle_mask][:, :2] + sides
    assert np.all(corners <= [P.width, P.height])


def test_default_obstacle_count_comes_from_params():
    assert sample_maps(RECORDINGS, 3, 0).obstacle_mask.sum() == 18


@pytest.mark.parametrize("params", [P, RECORDINGS], ids=["paper", "recordings"])
def test_starts_and_goals_are_collision_free_and_apart(params):
    maps = sample_maps(params, 100, 1, 6)
    state = as_state(maps)
    assert not core.blocked(params, maps.start, state).any()
    assert not core.blocked(params, maps.goal, state).any()
    assert np.all(np.hypot(*(maps.goal - maps.start).T) > params.goal_radius)


def test_every_sampled_map_is_solvable():
    for k in (1, 6):
        maps = sample_maps(RECORDINGS, 40, 2, k)
        for i in range(len(maps)):
            obstacles = maps.obstacles[i][maps.obstacle_mask[i]]
            assert is_solvable(RECORDINGS, maps.start[i], maps.goal[i], obstacles)


def test_solvability_agrees_with_the_simulators_collision_rule():
    maps = sample_maps(RECORDINGS, 8, 3, 6)
    for i in range(len(maps)):
        obstacles = maps.obstacles[i][maps.obstacle_mask[i]]
        assert reachable_by_simulator(RECORDINGS, maps.start[i], maps.goal[i], obstacles)


def test_walled_off_goal_is_not_solvable():
    start, goal = np.array([100.0, 150.0]), np.array([300.0, 150.0])
    wall = np.array([[195.0, 0.0, 10.0, 300.0]])
    assert is_solvable(P, start, goal, np.zeros((0, 4)))
    assert not is_solvable(P, start, goal, wall)
    assert not reachable_by_simulator(P, start, goal, wall)


def test_goal_boxed_in_by_four_obstacles_is_not_solvable():
    start, goal = np.array([50.0, 50.0]), np.array([300.0, 200.0])
    box = np.array(
        [[240, 140, 120, 10], [240, 250, 120, 10], [240, 140, 10, 120], [350, 140, 10, 120]], float
    )
    assert not is_solvable(P, start, goal, box)
    assert is_solvable(P, start, goal, box[:3])


@pytest.mark.parametrize("gap, solvable", [(12.0, True), (9.0, False)])
def test_a_gap_must_fit_the_humans_disc(gap, solvable):
    start, goal = np.array([100.0, 150.0]), np.array([300.0, 150.0])
    wall = np.array([[195.0, 0.0, 10.0, 140.0], [195.0, 140.0 + gap, 10.0, 300.0]])
    assert is_solvable(P, start, goal, wall) == solvable
    assert reachable_by_simulator(P, start, goal, wall) == solvable


def test_start_inside_an_obstacle_is_not_solvable():
    assert not is_solvable(
        P, np.array([100.0, 100.0]), np.array([300.0, 200.0]), np.array([[90.0, 90, 20, 20]])
    )


def test_mixed_maps_split_games_over_obstacle_counts():
    from guidepipe.env.maps import sample_mixed_maps

    params = EnvParams()
    maps = sample_mixed_maps(params, 10, seed=3, counts=[0, 1, 3])
    assert len(maps) == 10 and maps.obstacles.shape == (10, 3, 4)
    assert maps.obstacle_mask.sum(axis=1).tolist() == [0] * 4 + [1] * 3 + [3] * 3
    # Real obstacles come first; padding is masked out.
    assert not maps.obstacle_mask[:, 1:][maps.obstacle_mask.sum(axis=1) == 1].any()
    again = sample_mixed_maps(params, 10, seed=3, counts=[0, 1, 3])
    assert np.array_equal(maps.goal, again.goal) and np.array_equal(maps.obstacles, again.obstacles)


def test_fractional_side_bounds_round_inward():
    params = EnvParams(obstacle_min=30.5, obstacle_max=40.5)
    maps = sample_maps(params, 50, seed=1, n_obstacles=3)
    sides = maps.obstacles[maps.obstacle_mask][:, 2:]
    assert sides.min() >= 31 and sides.max() <= 40


def test_settings_that_admit_no_map_raise_instead_of_looping():
    """Too small for the goal radius looped forever; narrower than the disc, rng.integers refused the
    range (ValueError: low >= high). The CLI names the keys to change (tests/test_cli.py)."""
    from guidepipe.env.maps import NoSolvableMapError

    for params in (EnvParams(width=8), EnvParams(width=10, height=10)):
        with pytest.raises(NoSolvableMapError, match=r"no solvable map in \d+ draws on a \d+x\d+ map"):
            sample_maps(params, 2, seed=0, n_obstacles=0)
