"""The graph the planner searches: the human's lattice moves and which of them a leash can pull.

``pull_feasible`` marks, for every lattice point, the axis moves a taut leash can pull the human
along (a free robot spot at leash length whose leash crosses no obstacle); ``grid_graph`` builds
the lattice's 8-neighbour moves plus the pulled follow runs as a sparse graph, reversed so that a
Dijkstra from the goal region runs on it as it is (guidepipe.env.planning). Both are vectorized
over the grid: they run once per map and game.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from guidepipe.env import geometry
from guidepipe.env.params import EnvParams

# (di, dj, length): all 8 lattice moves (row = y, column = x).
NEIGHBOURS = tuple(
    (di, dj, float(np.hypot(di, dj))) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)
)
AXIS = {(0, -1): 0, (0, 1): 1, (-1, 0): 2, (1, 0): 3}  # lattice offset -> LEFT, RIGHT, UP, DOWN


def pull_feasible(
    params: EnvParams,
    xs: np.ndarray,
    ys: np.ndarray,
    obstacles: np.ndarray,
    angles: int = 5,
    where: np.ndarray | None = None,
) -> np.ndarray:
    """(4, ny, nx) whether a taut leash can pull a human standing there along each axis move.

    The human answers a taut leash along its dominant axis, so a pull needs a free robot spot at
    leash length within 45 degrees of the axis whose leash segment crosses no obstacle (sampled at
    ``angles`` angles). Near walls and in narrow corridors some pulls are impossible. Only points
    where ``where`` (ny, nx) is True are tested (the others are False).
    """
    # The walls' test is separable in x and y, so it runs on the (ny, nx) grid from 1-D arrays;
    # only points whose leash could reach an obstacle are gathered and tested one by one, with the
    # same arithmetic per point as ``h + leash * (cos, sin)`` on every point.
    out = np.zeros((4, ys.size, xs.size), dtype=bool)
    pending = np.ones((ys.size, xs.size), dtype=bool) if where is None else where.astype(bool)
    m = params.wall_margin
    base = np.array([np.pi, 0.0, -np.pi / 2, np.pi / 2])  # LEFT, RIGHT, UP, DOWN (y grows downward)
    offsets = sorted(np.linspace(-0.7, 0.7, angles), key=abs)  # straight pulls first: most succeed
    for a in range(4):
        todo = pending.copy()  # the points without a pull yet
        for off in offsets:
            step = params.leash * np.array([np.cos(base[a] + off), np.sin(base[a] + off)])
            rx, ry = xs + step[0], ys + step[1]
            on_map_y, on_map_x = ~((ry < m) | (ry > params.height - m)), ~((rx < m) | (rx > params.width - m))
            ok = todo & on_map_y[:, None] & on_map_x[None, :]  # the robot's spot on the map
            ok[_blocked(xs, ys, step, ok, params.radius, obstacles)] = False
            out[a] |= ok
            todo &= ~ok
    return out


def _blocked(
    xs: np.ndarray, ys: np.ndarray, step: np.ndarray, where: np.ndarray, radius: float, obstacles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(rows, columns) of the points of ``where`` whose robot spot ``point + step`` (its disc) or leash
    segment hits one of one map's ``obstacles`` (K,4; w, h >= 0, as maps and the importer guarantee)."""
    rx, ry = xs + step[0], ys + step[1]
    # The segment and the robot's disc lie in the box spanned by human and robot spot, widened by
    # the radius (and a unit of slack): outside it no rectangle can be hit.
    lo_x, hi_x = np.minimum(xs, rx) - radius - 1.0, np.maximum(xs, rx) + radius + 1.0
    lo_y, hi_y = np.minimum(ys, ry) - radius - 1.0, np.maximum(ys, ry) + radius + 1.0
    near = np.zeros_like(where)
    for x, y, w, h in obstacles:
        near |= ((lo_y < y + h) & (hi_y > y))[:, None] & ((lo_x < x + w) & (hi_x > x))[None, :]
    i, j = np.nonzero(where & near)
    if i.size == 0:
        return i, j
    x0, y0 = obstacles[:, 0:1], obstacles[:, 1:2]  # (K,1) bounds broadcast against the points
    rects = geometry.Rects(
        x0, y0, x0 + obstacles[:, 2:3], y0 + obstacles[:, 3:4], np.ones_like(x0, dtype=bool)
    )
    human = np.stack([xs[j], ys[i]], axis=1)
    robot = human + step
    hit = geometry.disc_hits(robot, radius, rects)
    clear = np.flatnonzero(~hit)
    hit[clear] = geometry.segment_hits(human[clear], robot[clear], rects)
    return i[hit], j[hit]


def grid_graph(
    free: np.ndarray,
    cost: np.ndarray,
    spacing: float,
    pullable: np.ndarray | None,
    push_cost: float,
    run: int = 1,
) -> sparse.csr_matrix:
    """The reversed directed graph over the free points (row b, column a for the move a->b, so a
    Dijkstra from the goal runs on it as it is): weight of a->b = length x mean node cost, times
    ``push_cost`` where the move from a cannot be pulled (the human only gets there by chance).

    With ``run`` > 1, a pull also carries the human ``run`` steps straight on, even through points
    where no pull is possible (its follow steps): those edges let the plan reach such places.

    Built row by row as CSR directly: every move is a fixed offset on the grid, so each offset gives
    one (ny, nx) layer of in-edges, and the layers in order of falling offset are each row's columns
    in rising order (the arrays ``.T.tocsr()`` of the forward graph would give; edge order decides
    Dijkstra's ties).
    """
    ny, nx = free.shape
    layers = []  # (flat offset b - a, valid (ny, nx) at b, weight (ny, nx) at b)
    for di, dj, length in NEIGHBOURS:
        a = (slice(max(0, -di), ny - max(0, di)), slice(max(0, -dj), nx - max(0, dj)))
        b = (slice(max(0, di), ny - max(0, -di)), slice(max(0, dj), nx - max(0, -dj)))
        ok = free[a] & free[b]
        if di and dj:  # no corner cutting through a blocked point
            ok &= free[a[0], b[1]] & free[b[0], a[1]]
        w = length * spacing * 0.5 * (cost[a] + cost[b])
        if pullable is not None:
            moves = ([AXIS[(0, dj)]] if dj else []) + ([AXIS[(di, 0)]] if di else [])
            can = np.all([pullable[m][a] for m in moves], axis=0)
            w = np.where(can, w, w * push_cost)
        layers.append(_layer(free.shape, b, di * nx + dj, ok, w))
    if pullable is not None and run > 1:
        for (di, dj), move in AXIS.items():  # a pull carries the human ``run`` steps (its follow run)
            layers.append(_run_layer(free, cost, spacing, pullable[move], di, dj, run))
    layers.sort(key=lambda layer: -layer[0])
    # Every (a, b) pair appears once (one offset each): no duplicates to sum.
    valid = np.stack([layer[1].ravel() for layer in layers], axis=1)  # (N, E)
    weight = np.stack([layer[2].ravel() for layer in layers], axis=1)
    source = np.arange(ny * nx, dtype=np.int32)[:, None] - np.array([layer[0] for layer in layers], np.int32)
    indptr = np.concatenate([[0], np.cumsum(valid.sum(axis=1))]).astype(np.int32)
    return sparse.csr_matrix((weight[valid], source[valid], indptr), shape=(ny * nx, ny * nx))


def _layer(shape, b, offset, ok, w) -> tuple[int, np.ndarray, np.ndarray]:
    """One offset's in-edges laid out at their destination b (a slice of the grid)."""
    valid = np.zeros(shape, dtype=bool)
    weight = np.zeros(shape)
    valid[b] = ok
    weight[b] = w
    return offset, valid, weight


def _run_layer(free, cost, spacing, pull_ok, di, dj, run) -> tuple[int, np.ndarray, np.ndarray]:
    """Edges a -> a + run*(di,dj) where a pull is possible at a and every point of the run is free."""
    ny, nx = free.shape
    si, sj = di * run, dj * run
    if abs(si) >= ny or abs(sj) >= nx:  # a lattice too small for a whole run: no such edges
        return si * nx + sj, np.zeros(free.shape, dtype=bool), np.zeros(free.shape)
    a = (slice(max(0, -si), ny - max(0, si)), slice(max(0, -sj), nx - max(0, sj)))
    ok = pull_ok[a] & free[a]
    total = cost[a].copy()
    for k in range(1, run + 1):
        sub = (slice(a[0].start + di * k, a[0].stop + di * k), slice(a[1].start + dj * k, a[1].stop + dj * k))
        ok &= free[sub]
        total += cost[sub]
    b = (slice(a[0].start + si, a[0].stop + si), slice(a[1].start + sj, a[1].stop + sj))
    return _layer(free.shape, b, si * nx + sj, ok, run * spacing * total / (run + 1))
