"""Distance fields on the human's lattice and the "carrot" the scripted guide walks to.

The human moves ``step_size`` along one axis per step from the start spot, so it always stands on
the lattice of ``guidepipe.env.maps.lattice``. For every game we run one Dijkstra (8-connected,
diagonals only where both axis neighbours are free) from the goal region (free lattice points
within ``goal_radius`` of the goal) over the points where the human's disc is free. Clearance is a
soft inflation: a point inside the clearance band around an obstacle costs more the deeper it is,
so paths keep ``clearance`` away from obstacles where they can and squeeze through a narrower gap
only where the inflated grid would disconnect the start from the goal (the fallback to clearance 0,
without a second search).

The graph it searches (the lattice moves, which of them a taut leash can pull, the pulled follow
runs) is built in guidepipe.env.lattice_graph. Fields of a batch are flattened into one array (offset per game) so per-step queries, walking the
path and choosing the carrot, are vectorized over the batch.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import csgraph

from guidepipe.env import geometry
from guidepipe.env.lattice_graph import grid_graph, pull_feasible
from guidepipe.env.maps import free_lattice, lattice
from guidepipe.env.params import DIRECTIONS, N_ACTIONS, EnvParams

# Cost multiplier at the obstacle face (depth 1 into the clearance band); 1 outside the band.
ZONE_WEIGHT = 4.0
# Cost multiplier of a move a taut leash cannot make (the human gets there only by its random steps).
PUSH_COST = 8.0


def obstacle_gap(params: EnvParams, xs: np.ndarray, ys: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
    """(len(ys), len(xs)) room the human has at each point: disc to nearest obstacle, centre to border margin."""
    r, m = params.radius, params.wall_margin  # the border rule tests the centre against wall_margin
    gap = np.minimum(
        np.minimum(xs[None, :] - m, params.width - m - xs[None, :]),
        np.minimum(ys[:, None] - m, params.height - m - ys[:, None]),
    )
    for x, y, w, h in obstacles:
        dx = np.maximum(np.maximum(x - xs, xs - (x + w)), 0.0)
        dy = np.maximum(np.maximum(y - ys, ys - (y + h)), 0.0)
        gap = np.minimum(gap, np.sqrt(dx[None, :] ** 2 + dy[:, None] ** 2) - r)
    return gap


def plan_one(
    params: EnvParams,
    start: np.ndarray,
    goal: np.ndarray,
    obstacles: np.ndarray,
    clearance: float,
    pulls: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One game's field: (xs, ys, dist (ny,nx) with inf where unreachable, next (ny*nx,) local index).

    ``next`` points one lattice step toward the goal region (to itself inside it or where unreachable).
    With ``pulls`` the moves a taut leash cannot make cost ``PUSH_COST`` times more.
    """
    xs, ys = lattice(params, np.asarray(start, dtype=float))
    free = free_lattice(params, xs, ys, obstacles)
    depth = 0.0
    if clearance > 0:
        depth = np.clip((clearance - obstacle_gap(params, xs, ys, obstacles)) / clearance, 0.0, 1.0)
    cost = 1.0 + ZONE_WEIGHT * depth * np.ones(free.shape)
    pullable = pull_feasible(params, xs, ys, obstacles, where=free) if pulls else None
    reverse = grid_graph(free, cost, params.step_size, pullable, PUSH_COST, params.human.follow_steps + 1)
    near_goal = (xs[None, :] - goal[0]) ** 2 + (ys[:, None] - goal[1]) ** 2 <= params.goal_radius**2
    sources = np.flatnonzero(near_goal & free)
    n = free.size
    if sources.size == 0:
        return xs, ys, np.full(free.shape, np.inf), np.arange(n)
    # Search backwards from the goal: distances and predecessors of the reversed graph.
    dist, pred, _ = csgraph.dijkstra(
        reverse, directed=True, indices=sources, min_only=True, return_predecessors=True
    )
    nxt = np.where(pred >= 0, pred, np.arange(n))
    return xs, ys, dist.reshape(free.shape), nxt


@dataclass(frozen=True)
class FieldBatch:
    """Distance fields of B games flattened into one array; ``offset[b]`` is game b's first node."""

    x0: np.ndarray  # (B,) first lattice x of each game
    y0: np.ndarray  # (B,)
    nx: np.ndarray  # (B,) lattice width
    ny: np.ndarray  # (B,)
    offset: np.ndarray  # (B,)
    dist: np.ndarray  # (N,) planned cost to the goal region (inf: blocked / unreachable)
    next: np.ndarray  # (N,) global index of the next node toward the goal
    points: np.ndarray  # (N,2) coordinates of every node
    spacing: float

    def node(self, pos: np.ndarray, games: np.ndarray | None = None) -> np.ndarray:
        """(B,) global index of the lattice node nearest to each game's position ``pos`` (B,2);
        with ``games`` (indices), ``pos`` holds the positions of those games only."""
        x0, y0, nx, ny, offset = (self.x0, self.y0, self.nx, self.ny, self.offset)
        if games is not None:
            x0, y0, nx, ny, offset = x0[games], y0[games], nx[games], ny[games], offset[games]
        j = np.clip(np.rint((pos[:, 0] - x0) / self.spacing), 0, nx - 1).astype(np.int64)
        i = np.clip(np.rint((pos[:, 1] - y0) / self.spacing), 0, ny - 1).astype(np.int64)
        return offset + i * nx + j

    def distance(self, pos: np.ndarray) -> np.ndarray:
        """(B,) planned distance at arbitrary positions: the nearest lattice node's, plus the offset to it.

        Where the nearest node is blocked, the best of its 3x3 neighbourhood is used.
        """
        idx = self.node(pos)
        out = self.dist[idx] + np.linalg.norm(self.points[idx] - pos, axis=1)
        blocked = np.flatnonzero(~np.isfinite(self.dist[idx]))
        if blocked.size:
            at = pos[blocked]
            best = np.full(blocked.size, np.inf)
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    other = self.node(at + self.spacing * np.array([dj, di], dtype=float), blocked)
                    best = np.minimum(
                        best, self.dist[other] + np.linalg.norm(self.points[other] - at, axis=1)
                    )
            out[blocked] = best
        return out

    def path(self, pos: np.ndarray, n_nodes: int) -> np.ndarray:
        """(B, n_nodes+1, 2) the planned path from each position's node, following ``next``."""
        return self.points[self.path_nodes(pos, n_nodes)]

    def path_nodes(self, pos: np.ndarray, n_nodes: int) -> np.ndarray:
        """(B, n_nodes+1) the lattice nodes of ``path`` (the nodes first, their points in one gather
        after: about twice as fast as a gather per step)."""
        nodes = np.empty((n_nodes + 1, pos.shape[0]), dtype=np.int64)
        nodes[0] = self.node(pos)
        for k in range(1, n_nodes + 1):
            nodes[k] = self.next[nodes[k - 1]]
        return nodes.T


def plan_batch(
    params: EnvParams,
    start: np.ndarray,
    goal: np.ndarray,
    obstacles: np.ndarray,
    obstacle_mask: np.ndarray,
    clearance: np.ndarray | float,
    pulls: bool = True,
) -> FieldBatch:
    """Plan every game of a batch (a python loop over games: once per episode)."""
    n = start.shape[0]
    clearance = np.broadcast_to(np.asarray(clearance, dtype=float), (n,))
    parts, offset, total = [], np.zeros(n, dtype=np.int64), 0
    for b in range(n):
        xs, ys, dist, nxt = plan_one(
            params, start[b], goal[b], obstacles[b][obstacle_mask[b]], clearance[b], pulls
        )
        gx, gy = np.meshgrid(xs, ys)
        parts.append((xs, ys, dist.ravel(), nxt + total, np.stack([gx.ravel(), gy.ravel()], axis=1)))
        offset[b] = total
        total += dist.size
    return FieldBatch(
        x0=np.array([p[0][0] for p in parts]),
        y0=np.array([p[1][0] for p in parts]),
        nx=np.array([p[0].size for p in parts], dtype=np.int64),
        ny=np.array([p[1].size for p in parts], dtype=np.int64),
        offset=offset,
        dist=np.concatenate([p[2] for p in parts]),
        next=np.concatenate([p[3] for p in parts]),
        points=np.concatenate([p[4] for p in parts]),
        spacing=params.step_size,
    )


def visible(
    a: np.ndarray, b: np.ndarray, obstacles: np.ndarray, mask: np.ndarray, width: float = 0.0
) -> np.ndarray:
    """True where segment a->b (B,2) crosses no obstacle; with ``width`` > 0 also its two side lines."""
    return _visible(a, b, geometry.Rects.of(obstacles, mask), width)


def _visible(a: np.ndarray, b: np.ndarray, rects: geometry.Rects, width: float) -> np.ndarray:
    ok = np.ones(a.shape[0], dtype=bool)
    # A segment (and its side lines) stays in the box of its ends widened by ``width``: only the
    # segments whose box meets a rectangle (w, h >= 0, as maps and the importer guarantee) can be
    # blocked, so only those are tested, and those with a non-finite end, which have no box.
    pad = width + 1.0
    lo, hi = np.minimum(a, b) - pad, np.maximum(a, b) + pad
    near = np.flatnonzero(
        (
            (lo[:, 0] < rects.x1) & (hi[:, 0] > rects.x0) & (lo[:, 1] < rects.y1) & (hi[:, 1] > rects.y0)
            & rects.mask
        ).any(axis=0)
        | ~np.isfinite(lo).all(axis=1)
        | ~np.isfinite(hi).all(axis=1)
    )  # fmt: skip
    if near.size == 0:
        return ok
    a, b, rects = a[near], b[near], rects.take(near)
    seen = ~geometry.segment_hits(a, b, rects)
    if width > 0:
        d = b - a
        norm = np.maximum(np.linalg.norm(d, axis=1, keepdims=True), geometry.EPS)
        side = width * np.stack([-d[:, 1], d[:, 0]], axis=1) / norm
        for s in (side, -side):
            seen &= ~geometry.segment_hits(a + s, b + s, rects)
    ok[near] = seen
    return ok


def _near_the_prefix(
    human: np.ndarray, path: np.ndarray, tested: np.ndarray, rects: geometry.Rects, pad: float
) -> tuple[geometry.Rects, np.ndarray]:
    """The rectangles meeting each game's box of its human and tested path nodes (widened by ``pad``,
    as ``_visible`` widens a segment's), the others masked and the slots cut to the most any game
    keeps; and which games keep one. A game with a non-finite point keeps all of its rectangles."""
    lo, hi = human - pad, human + pad
    for c in range(2):  # per coordinate, reduced along the contiguous node axis: several times faster
        along = path[..., c]
        lo[:, c] = np.minimum(np.where(tested, along, np.inf).min(axis=1) - pad, lo[:, c])
        hi[:, c] = np.maximum(np.where(tested, along, -np.inf).max(axis=1) + pad, hi[:, c])
    finite = np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1)
    near = rects.mask & (
        ((lo[:, 0] < rects.x1) & (hi[:, 0] > rects.x0) & (lo[:, 1] < rects.y1) & (hi[:, 1] > rects.y0))
        | ~finite
    )
    keep = near.sum(axis=0)
    slots = int(keep.max()) if keep.size else 0
    order = np.argsort(~near, axis=0, kind="stable")[:slots]  # each game's kept rectangles first
    cut = [np.take_along_axis(a, order, axis=0) for a in rects]
    cut[-1] = np.take_along_axis(near, order, axis=0)
    return geometry.Rects(*cut), keep > 0


def carrot(
    params: EnvParams,
    fields: FieldBatch,
    human: np.ndarray,
    goal: np.ndarray,
    obstacles: np.ndarray,
    mask: np.ndarray,
    ahead: np.ndarray | float,
    los_width: float = 0.0,
) -> np.ndarray:
    """(B,2) the point on each human's planned path about ``leash + ahead`` away, in its line of sight.

    Walks the path from the human's node; the carrot is the first path point at least
    ``leash + ahead`` (straight-line) from the human, or the last one before the line of sight
    (the leash segment, ``los_width`` thick) would cross an obstacle. At the end of the path the
    goal centre is used when visible, so the last pull leads into the goal region.
    """
    n = human.shape[0]
    reach = params.leash + np.broadcast_to(np.asarray(ahead, dtype=float), (n,))
    n_nodes = int(np.ceil(1.5 * reach.max() / params.step_size)) + 2
    nodes = fields.path_nodes(human, n_nodes)  # (B, M)
    m = nodes.shape[1]
    # Past the path's end (inside the goal region) aim at the goal centre: the path stays on its node.
    ended = np.concatenate([np.zeros((n, 1), bool), nodes[:, 1:] == nodes[:, :-1]], axis=1)
    path = fields.points[nodes]
    game, node = np.nonzero(ended)
    path[game, node] = goal[game]
    dx, dy = path[..., 0] - human[:, None, 0], path[..., 1] - human[:, None, 1]
    far = np.sqrt(dx * dx + dy * dy) >= reach[:, None]  # np.linalg.norm's sum, per coordinate
    # Only the nodes up to the first far one decide the carrot: the line of sight of the later ones
    # is not tested (they count as seen, which leaves k below unchanged), half the segment tests.
    first_raw = np.where(far.any(axis=1), np.argmax(far, axis=1), m - 1)
    tested = np.arange(m)[None, :] <= first_raw[:, None]
    rects = geometry.Rects.of(obstacles, mask)
    # Every tested segment lies in the box of its game's human and tested nodes, so a rectangle that
    # box misses blocks none of them: only the games it meets are tested, against those rectangles.
    rects, games = _near_the_prefix(human, path, tested, rects, los_width + 1.0)
    tested &= games[:, None]
    game, node = np.nonzero(tested)
    seen = np.ones((n, m), dtype=bool)
    seen[game, node] = _visible(human[game], path[game, node], rects.take(game), los_width)
    seen = np.logical_and.accumulate(seen, axis=1)
    seen[:, 0] = True
    first_far = np.where(np.any(far & seen, axis=1), np.argmax(far & seen, axis=1), m)
    last_seen = m - 1 - np.argmax(seen[:, ::-1], axis=1)
    k = np.minimum(first_far, last_seen)
    return path[np.arange(n), k]


def follow_run_gains(
    params: EnvParams,
    fields: FieldBatch,
    human: np.ndarray,
    obstacles: np.ndarray,
    obstacle_mask: np.ndarray,
    run_margin: float,
) -> np.ndarray:
    """(B,4) how much closer to the goal on ``fields`` a pull along each axis brings the human (its
    run of ``1 + follow_steps`` steps), -inf where the run comes within ``run_margin`` of an obstacle,
    leaves the map or ends off the field: the scripted expert's pull checks and the pull flags."""
    run = params.human.follow_steps + 1
    here = fields.distance(human)
    gain = np.full((human.shape[0], N_ACTIONS - 1), -np.inf)
    for a in range(N_ACTIONS - 1):
        ok = np.ones(human.shape[0], dtype=bool)
        for k in range(1, run + 1):
            pos = human + k * params.step_size * DIRECTIONS[a]
            ok &= ~geometry.disc_hits_rects(pos, params.radius + run_margin, obstacles, obstacle_mask)
            ok &= ~geometry.disc_outside_map(pos, params.wall_margin, params.width, params.height)
        there = fields.distance(human + run * params.step_size * DIRECTIONS[a])
        with np.errstate(invalid="ignore"):  # inf - inf where the human is off the field
            gain[:, a] = np.where(ok & np.isfinite(there), here - there, -np.inf)
    return gain
