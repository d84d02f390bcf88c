"""The planner's distance field, its lookups and the carrot (guidepipe.env.planning)."""

from __future__ import annotations

import numpy as np
import pytest

from guidepipe.env import geometry, lattice_graph, planning
from guidepipe.env.maps import sample_maps
from guidepipe.env.params import DOWN, LEFT, RIGHT, UP, EnvParams

SMALL = EnvParams(width=120.0, height=60.0, goal_radius=4.0)
START = np.array([10.0, 30.0])
GOAL = np.array([110.0, 30.0])
WALL = np.array([[55.0, 0.0, 10.0, 40.0]])  # x 55..65 from the top down to y=40: pass below it


def field(obstacles, clearance=0.0, pulls=False, params=SMALL):
    k = max(len(obstacles), 1)
    rects = np.zeros((1, k, 4))
    mask = np.zeros((1, k), dtype=bool)
    rects[0, : len(obstacles)] = obstacles
    mask[0, : len(obstacles)] = True
    return planning.plan_batch(params, START[None], GOAL[None], rects, mask, clearance, pulls)


def test_open_map_distance_is_the_straight_line():
    f = field(np.zeros((0, 4)))
    # The nearest goal-region point on the start's row is x=106: 96 units straight on.
    assert f.distance(START[None])[0] == pytest.approx(96.0)
    assert f.distance(np.array([[60.0, 30.0]]))[0] == pytest.approx(46.0)


def test_wall_distance_goes_around_it():
    f = field(WALL)
    d = f.distance(START[None])[0]
    # The human's disc must pass x 55..65 at y >= 45: a lower bound is that polyline's length,
    # an upper bound a hugging polyline stretched by the 8-connected lattice's worst ratio.
    low = np.hypot(45, 15) + 10 + np.hypot(41, 15)
    high = (np.hypot(40, 15) + 20 + np.hypot(36, 15)) * 1.0824
    assert low - 1e-9 <= d <= high
    inside = np.array([[60.0, 20.0]])
    assert np.isinf(f.dist[f.node(inside)][0])


def test_next_pointer_descends_to_the_goal():
    f = field(WALL, clearance=4.0)
    idx = f.node(START[None])
    for _ in range(200):
        nxt = f.next[idx]
        if nxt[0] == idx[0]:
            break
        assert f.dist[nxt][0] < f.dist[idx][0]
        idx = nxt
    assert np.hypot(*(f.points[idx[0]] - GOAL)) <= SMALL.goal_radius


def test_distance_at_off_lattice_points_uses_the_nearest_node():
    f = field(np.zeros((0, 4)))
    pos = np.array([[20.7, 30.4]])
    node = f.points[f.node(pos)[0]]
    assert np.allclose(node, [20.0, 30.0])
    assert f.distance(pos)[0] == pytest.approx(86.0 + np.hypot(0.7, 0.4))


def test_clearance_never_disconnects_a_narrow_gap():
    # Two blocks leave a 14-wide gap; a clearance of 20 would close it if it were a hard inflation.
    params = EnvParams(width=120.0, height=60.0, goal_radius=4.0)
    gap = np.array([[55.0, 0.0, 10.0, 23.0], [55.0, 37.0, 10.0, 23.0]])
    f = field(gap, clearance=20.0, params=params)
    assert np.isfinite(f.distance(START[None])[0])
    assert f.distance(START[None])[0] > field(gap, clearance=0.0, params=params).distance(START[None])[0]


def test_pulls_near_a_wall():
    xs, ys = np.array([30.0]), np.array([10.0])
    can = lattice_graph.pull_feasible(SMALL, xs, ys, np.zeros((0, 4)))[:, 0, 0]
    # 10 below the top edge nothing can stand 35+ units up; 50 to the right is free.
    assert not can[UP] and can[RIGHT] and can[DOWN] and not can[LEFT]


def test_carrot_is_in_line_of_sight_along_the_path():
    params = EnvParams(goal_radius=12.5, n_obstacles=6)
    maps = sample_maps(params, 6, seed=4242)
    f = planning.plan_batch(params, maps.start, maps.goal, maps.obstacles, maps.obstacle_mask, 6.0)
    human = f.points[f.node(maps.start)]
    for _ in range(60):  # walk the humans along their paths, checking the carrot at every point
        c = planning.carrot(params, f, human, maps.goal, maps.obstacles, maps.obstacle_mask, 8.0)
        assert not geometry.segment_hits_rects(human, c, maps.obstacles, maps.obstacle_mask).any()
        # One path step past the carrot distance: at most an 8-unit pull run, or the goal centre.
        assert np.all(np.linalg.norm(c - human, axis=1) <= params.leash + 8.0 + 8.0 + params.goal_radius)
        human = f.points[f.next[f.node(human)]]


def _carrot_testing_every_node(params, fields, human, goal, obstacles, mask, ahead, los_width):
    """The carrot's definition spelt out: the line of sight of every path node tested."""
    n = human.shape[0]
    reach = params.leash + np.broadcast_to(np.asarray(ahead, dtype=float), (n,))
    path = fields.path(human, int(np.ceil(1.5 * reach.max() / params.step_size)) + 2)
    m = path.shape[1]
    ended = np.concatenate([np.zeros((n, 1), bool), np.all(path[:, 1:] == path[:, :-1], axis=2)], axis=1)
    path = np.where(ended[..., None], goal[:, None, :], path)
    rep = np.repeat
    seen = planning.visible(
        rep(human, m, 0), path.reshape(-1, 2), rep(obstacles, m, 0), rep(mask, m, 0), los_width
    )
    seen = np.cumprod(seen.reshape(n, m), axis=1).astype(bool)
    seen[:, 0] = True
    far = np.linalg.norm(path - human[:, None, :], axis=2) >= reach[:, None]
    first_far = np.where(np.any(far & seen, axis=1), np.argmax(far & seen, axis=1), m)
    last_seen = m - 1 - np.argmax(seen[:, ::-1], axis=1)
    return path[np.arange(n), np.minimum(first_far, last_seen)]


@pytest.mark.parametrize("n_obstacles", [0, 1, 3, 6])
def test_carrot_tests_only_the_nodes_it_needs_and_finds_the_same_point(n_obstacles):
    """Also only the rectangles near a game's path: the same points as testing all of them."""
    params = EnvParams(goal_radius=12.5, n_obstacles=n_obstacles)
    maps = sample_maps(params, 40, seed=7)
    f = planning.plan_batch(params, maps.start, maps.goal, maps.obstacles, maps.obstacle_mask, 8.0)
    rng = np.random.default_rng(0)
    human = rng.uniform([0.0, 0.0], [params.width, params.height], (40, 2))  # anywhere, also blocked
    for ahead, width in ((8.0, params.radius), (rng.uniform(0.0, 30.0, 40), 0.0)):
        args = (params, f, human, maps.goal, maps.obstacles, maps.obstacle_mask, ahead, width)
        np.testing.assert_array_equal(planning.carrot(*args), _carrot_testing_every_node(*args))


def _pulls_point_by_point(params, xs, ys, obstacles, angles=5):
    """pull_feasible's rule written out per point and angle (the reference for its grid version)."""
    out = np.zeros((4, ys.size, xs.size), dtype=bool)
    rects, mask = obstacles[None], np.ones((1, len(obstacles)), dtype=bool)
    base = np.array([np.pi, 0.0, -np.pi / 2, np.pi / 2])
    for a in range(4):
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                human = np.array([[x, y]])
                for off in np.linspace(-0.7, 0.7, angles):
                    robot = human + params.leash * np.array([np.cos(base[a] + off), np.sin(base[a] + off)])
                    if geometry.disc_outside_map(robot, params.wall_margin, params.width, params.height)[0]:
                        continue
                    if len(obstacles) and (
                        geometry.disc_hits_rects(robot, params.radius, rects, mask)[0]
                        or geometry.segment_hits_rects(human, robot, rects, mask)[0]
                    ):
                        continue
                    out[a, i, j] = True
                    break
    return out


@pytest.mark.parametrize("n_obstacles", [0, 1, 3])
def test_pull_feasible_matches_the_rule_point_by_point(n_obstacles):
    params = EnvParams(
        width=120.0,
        height=90.0,
        leash=20.0,
        step_size=6.0,
        wall_margin=2.0,
        obstacle_min=15.0,
        obstacle_max=30.0,
        goal_radius=10.0,
    )
    maps = sample_maps(params, 3, seed=n_obstacles, n_obstacles=n_obstacles)
    for b in range(3):
        obstacles = maps.obstacles[b][maps.obstacle_mask[b]]
        xs, ys = planning.lattice(params, maps.start[b])
        fast = lattice_graph.pull_feasible(params, xs, ys, obstacles)
        assert np.array_equal(fast, _pulls_point_by_point(params, xs, ys, obstacles))
        assert 0 < fast.sum() < fast.size  # walls (and obstacles) rule some pulls out
        free = planning.free_lattice(params, xs, ys, obstacles)
        assert np.array_equal(lattice_graph.pull_feasible(params, xs, ys, obstacles, where=free), fast & free)


def test_grid_graph_holds_exactly_the_lattice_moves():
    """Every edge of the reversed graph is a free 8-neighbour move (no corner cutting) or a pulled
    run of follow_steps + 1 steps, with its weight, and the columns of each row are sorted."""
    free = np.ones((7, 9), dtype=bool)
    free[3, 4] = free[1, 1] = False
    rng = np.random.default_rng(0)
    cost = 1.0 + rng.random(free.shape)
    pullable = rng.random((4, *free.shape)) < 0.7
    run = 3
    reverse = lattice_graph.grid_graph(free, cost, 2.0, pullable, 8.0, run)
    assert reverse.has_sorted_indices
    ny, nx = free.shape
    expected = {}
    for i in range(ny):
        for j in range(nx):
            if not free[i, j]:
                continue
            for di, dj, length in lattice_graph.NEIGHBOURS:
                ti, tj = i + di, j + dj
                if not (0 <= ti < ny and 0 <= tj < nx) or not free[ti, tj]:
                    continue
                if di and dj and not (free[i, tj] and free[ti, j]):
                    continue
                moves = ([lattice_graph.AXIS[(0, dj)]] if dj else []) + (
                    [lattice_graph.AXIS[(di, 0)]] if di else []
                )
                w = length * 2.0 * 0.5 * (cost[i, j] + cost[ti, tj])
                expected[(ti * nx + tj, i * nx + j)] = w if all(pullable[m][i, j] for m in moves) else w * 8.0
            for (di, dj), move in lattice_graph.AXIS.items():
                cells = [(i + k * di, j + k * dj) for k in range(run + 1)]
                if pullable[move][i, j] and all(0 <= a < ny and 0 <= c < nx and free[a, c] for a, c in cells):
                    ti, tj = cells[-1]
                    expected[(ti * nx + tj, i * nx + j)] = (
                        run * 2.0 * sum(cost[a, c] for a, c in cells) / (run + 1)
                    )
    coo = reverse.tocoo()
    got = {(int(r), int(c)): float(w) for r, c, w in zip(coo.row, coo.col, coo.data, strict=True)}
    assert got.keys() == expected.keys()
    assert all(got[k] == pytest.approx(expected[k], rel=1e-12) for k in expected)


def test_a_lattice_narrower_than_a_follow_run_still_plans():
    """A 3-row lattice cannot hold a pull's 4-step run across it; planning used to fail on the slice."""
    params = EnvParams(width=40.0, height=5.0, radius=1.0, goal_radius=4.0)
    xs, ys, dist, _ = planning.plan_one(
        params, np.array([3.0, 2.5]), np.array([37.0, 2.5]), np.zeros((0, 4)), 8.0
    )
    assert len(ys) < params.human.follow_steps + 1 < len(xs)
    assert np.isfinite(dist).all() and dist.max() > 0
