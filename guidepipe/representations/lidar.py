"""Lidar: ``n_rays`` rays cast from the robot's centre, three channels, plus the goal offset.

Features (float32, ``3 * n_rays + 2``): ``[goal channel (n_rays), human channel (n_rays),
obstacle-or-wall channel (n_rays), (goal - robot) / (width, height)]``. Ray ``k`` points at angle
``2 pi k / n_rays`` from +x toward +y; y grows downward, so ray 0 points right, ray ``n_rays/4``
down, ray ``n_rays/2`` left.

Each ray reports the distance to the NEAREST thing it meets, in that thing's channel, and
``max_range`` in the other two channels (nothing within range: ``max_range`` everywhere). All
values are divided by ``max_range``, so they lie in [0, 1]. Everything occludes everything, as in
the original's "distances measured until the other player, goal or obstacle detected".
Exact ties go to goal, then human, then obstacle.

Shapes: the goal is the disc of ``goal_radius`` around the goal centre (the success region: the
meaningful target), with the goal radius of the env the representation was built for, i.e. the
data's env; it is kept when a checkpoint is evaluated on an env with another goal radius, so the
agent sees what it was trained on. The human is a disc of the player ``radius``. Obstacles are
the rectangles; the map border is a wall. A ray that starts inside the goal disc or the human's
disc passes through it (no hit): standing in the goal region or on the human's spot (as at reset)
must not blind the robot to everything else, which is what reading 0 on every ray would do (the
goal offset still says where the goal is). A ray starting inside an obstacle reads obstacle 0 (not
reachable in a game). A robot off the map (the recorded guides leave it by up to 32 units: 7.5% of
the recordings' kept rows; never in the simulator) casts its rays from the nearest point of the map, as
if it stood on the border: from outside, the wall would hide the human and everything else, and
those rows would teach the policy nothing. The goal offset uses the robot's own position.

Vectorized over states x rays x shapes in float32: rays are grouped by quadrant so each slab test
needs no min/max of entry and exit; per quadrant only the (state, rectangle) pairs that can be
hit (in range, not behind the robot) are computed, ranked so each pass touches each state once;
a disc is cast only against the blocks of rays its angular extent reaches. Chunks of states keep
the working set in cache. About 70-80k states/s on one core here (bench/bench_lidar.py).
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import State
from guidepipe.representations.base import Reach, Representation

INF = np.float32(np.inf)
CHUNK = 1024  # states per pass: big enough to amortise numpy calls, small enough to stay in cache
BORDER_INSET = 1e-6  # a robot off the map casts from this far inside its border
FACE_SLACK = 1e-6  # map units rectangles are widened by in the ray test (far below a reading's resolution)


class Lidar(Representation):
    name = "lidar"
    uses = ("n_rays", "max_range")
    geometry_fields = ("width", "height", "radius", "goal_radius")
    layout = "goal[n_rays], human[n_rays], obstacle_or_wall[n_rays] (distance / max_range), goal - robot (2)"

    def _setup(self) -> None:
        n = self.options.n_rays
        angles = 2.0 * np.pi * np.arange(n) / n
        directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        # The rays along the axes exactly so (cos(pi/2) is 6e-17, which tilted the vertical rays)
        self.directions = np.where(np.abs(directions) < 1e-12, 0.0, directions)
        # A tiny stand-in for exact zeros keeps every ray in one quadrant and 1/d finite.
        d = np.where(self.directions == 0.0, 1e-30, self.directions)
        self._dx = d[:, 0].astype(np.float32)
        self._dy = d[:, 1].astype(np.float32)
        self._quadrants = []
        for sx in (1.0, -1.0):
            for sy in (1.0, -1.0):
                idx = np.flatnonzero((np.sign(d[:, 0]) == sx) & (np.sign(d[:, 1]) == sy))
                if len(idx):
                    assert idx[-1] - idx[0] + 1 == len(idx), "rays of a quadrant are contiguous"
                    inv_x = (1.0 / np.abs(d[idx, 0])).astype(np.float32)
                    inv_y = (1.0 / np.abs(d[idx, 1])).astype(np.float32)
                    self._quadrants.append((sx, sy, slice(idx[0], idx[-1] + 1), inv_x, inv_y))
        # Blocks of about 45 degrees of rays: (slice, middle angle, half angular span) for the disc casts.
        step = 2.0 * np.pi / n
        bounds = np.linspace(0, n, min(8, n) + 1).round().astype(int)
        self._blocks = [
            (slice(lo, hi), (lo + hi - 1) / 2 * step, (hi - 1 - lo) / 2 * step)
            for lo, hi in zip(bounds[:-1], bounds[1:], strict=True)
        ]

    def frame_shape(self) -> tuple[int, ...]:
        return (3 * self.options.n_rays + 2,)

    def frame_bounds(self, reach: Reach) -> tuple[np.ndarray, np.ndarray]:
        n, offset = self.options.n_rays, reach.player / reach.span  # rays in [0, 1]; goal - robot
        return np.concatenate([np.zeros(3 * n), -offset]), np.concatenate([np.ones(3 * n), offset])

    def frame_features(self, state: State) -> np.ndarray:
        robot = np.asarray(state.robot, dtype=np.float64)
        human = np.asarray(state.human, dtype=np.float64)
        goal = np.asarray(state.goal, dtype=np.float64)
        rects = np.asarray(state.obstacles, dtype=np.float64)
        mask = np.asarray(state.obstacle_mask, dtype=bool)
        batch, n = robot.shape[0], self.options.n_rays
        out = np.empty((batch, 3 * n + 2), dtype=np.float32)
        for s in range(0, batch, CHUNK):
            e = min(s + CHUNK, batch)
            rays = self._cast(self._origin(robot[s:e]), human[s:e], goal[s:e], rects[s:e], mask[s:e])
            out[s:e, : 3 * n] = rays.reshape(e - s, 3 * n)
        out[:, 3 * n :] = (goal - robot) / (self.geometry.width, self.geometry.height)
        return out

    def _origin(self, robot: np.ndarray) -> np.ndarray:
        """Where the rays start: the robot, or for a robot off the map the nearest point just inside it
        (1e-6 in, so the two rays along the border read alike and the mirrors stay exact)."""
        size = np.array([self.geometry.width, self.geometry.height])
        off = ((robot < 0) | (robot > size)).any(axis=1, keepdims=True)
        return np.where(off, np.clip(robot, BORDER_INSET, size - BORDER_INSET), robot)

    def _cast(self, origin, human, goal, rects, mask) -> np.ndarray:
        """(c,3,n_rays) normalised channel distances for one chunk of states."""
        rays = np.empty((origin.shape[0], 3, self.options.n_rays), dtype=np.float32)
        self._discs(goal - origin, self.geometry.goal_radius, rays[:, 0])
        self._discs(human - origin, self.geometry.radius, rays[:, 1])
        self._walls_and_rects(origin, rects, mask, rays[:, 2])
        return _nearest_wins(rays, self.options.max_range)

    def _discs(self, centre: np.ndarray, radius: float, out: np.ndarray) -> None:
        """Distance along each ray to a disc at ``centre`` (relative to the origin, (c,2)), inf if missed.

        Rays come in blocks of about 45 degrees; a state's disc is cast only against the blocks its
        angular extent can reach, since a disc seen from outside covers a narrow fan of rays.
        """
        cx, cy = centre[:, 0], centre[:, 1]
        q2 = cx * cx + cy * cy - radius * radius  # squared tangent length; <= 0: origin inside
        out[...] = INF
        near = (q2 > 0) & (q2 < (self.options.max_range + radius) ** 2 - radius * radius)
        distance = np.sqrt(np.maximum(q2 + radius * radius, 1e-300))
        half_angle = np.arcsin(np.minimum(radius / distance, 1.0))
        heading = np.arctan2(cy, cx)
        for rays, middle, half_span in self._blocks:
            gap = np.abs((heading - middle + np.pi) % (2 * np.pi) - np.pi)
            rows = np.flatnonzero(near & (gap <= half_angle + half_span + 1e-6))
            if len(rows):
                out[rows, rays] = _disc_distances(
                    cx[rows], cy[rows], q2[rows], self._dx[rays], self._dy[rays]
                )
        out[q2 <= 0] = INF  # from inside, a disc is not an occluder

    def _walls_and_rects(
        self, origin: np.ndarray, rects: np.ndarray, mask: np.ndarray, out: np.ndarray
    ) -> None:
        """Distance along each ray to the nearest wall or rectangle, per quadrant of rays."""
        ox, oy = origin[:, 0], origin[:, 1]
        x0 = rects[..., 0] - ox[:, None]
        x1 = x0 + rects[..., 2]
        y0 = rects[..., 1] - oy[:, None]
        y1 = y0 + rects[..., 3]
        inside = np.any((x0 <= 0) & (x1 >= 0) & (y0 <= 0) & (y1 >= 0) & mask, axis=1)
        # Rectangles are closed: a ray along a face touches it. The slabs are widened by FACE_SLACK so
        # that a ray exactly on a face line (a recorded guide level with an obstacle's side, on integer
        # coordinates) counts as a touch on either side, and a mirrored state reads the mirrored rays.
        x0, y0, x1, y1 = x0 - FACE_SLACK, y0 - FACE_SLACK, x1 + FACE_SLACK, y1 + FACE_SLACK
        gap_x = np.maximum(np.maximum(x0, -x1), 0.0)
        gap_y = np.maximum(np.maximum(y0, -y1), 0.0)
        in_range = mask & (gap_x * gap_x + gap_y * gap_y <= self.options.max_range**2)
        width, height = self.geometry.width, self.geometry.height
        for sx, sy, rays, inv_x, inv_y in self._quadrants:
            # Coordinates along the quadrant's positive directions: near and far faces of each slab.
            x_near, x_far = (x0, x1) if sx > 0 else (-x1, -x0)
            y_near, y_far = (y0, y1) if sy > 0 else (-y1, -y0)
            # At least BORDER_INSET: a ray along the border from a robot on it runs along the wall, it
            # does not meet it (0 * the 1e30 of an axis ray's other component would read 0).
            wall_x = np.maximum(width - ox if sx > 0 else ox, BORDER_INSET).astype(np.float32)[:, None]
            wall_y = np.maximum(height - oy if sy > 0 else oy, BORDER_INSET).astype(np.float32)[:, None]
            acc = wall_x * inv_x
            np.minimum(acc, wall_y * inv_y, out=acc)
            ahead = in_range & (x_far >= 0) & (y_far >= 0)
            _min_over_rects(acc, ahead, (x_near, x_far, y_near, y_far), inv_x, inv_y)
            out[:, rays] = acc
        out[inside] = 0.0


def _disc_distances(cx, cy, q2, dx, dy) -> np.ndarray:
    """(rows, rays) entry distances into discs with squared tangent lengths ``q2`` > 0, inf if missed."""
    q2 = q2.astype(np.float32)[:, None]
    proj = cx.astype(np.float32)[:, None] * dx
    proj += cy.astype(np.float32)[:, None] * dy
    # The ray meets the disc iff its projection reaches the tangent length (this excludes behind).
    missed = proj < np.sqrt(q2)
    disc = proj * proj - q2
    np.maximum(disc, 0.0, out=disc)
    np.sqrt(disc, out=disc)
    np.subtract(proj, disc, out=disc)
    np.copyto(disc, INF, where=missed)
    return disc


def _min_over_rects(acc, ahead, faces, inv_x, inv_y) -> None:
    """``acc = min(acc, entry distance)`` over the rectangles ``ahead`` (c,K) of each state, in place.

    Rank ``j`` takes each state's j-th candidate, so a pass updates distinct rows of ``acc``.
    """
    counts = ahead.sum(axis=1)
    order = np.argsort(~ahead, axis=1, kind="stable")
    x_near, x_far, y_near, y_far = faces
    for j in range(int(counts.max()) if len(counts) else 0):
        rows = np.flatnonzero(counts > j)
        k = order[rows, j]
        t_in = x_near[rows, k].astype(np.float32)[:, None] * inv_x
        t_other = y_near[rows, k].astype(np.float32)[:, None] * inv_y
        np.maximum(t_in, t_other, out=t_in)
        t_out = x_far[rows, k].astype(np.float32)[:, None] * inv_x
        np.multiply(y_far[rows, k].astype(np.float32)[:, None], inv_y, out=t_other)
        np.minimum(t_out, t_other, out=t_out)
        np.copyto(t_in, INF, where=t_out < t_in)  # slabs do not overlap: the ray misses
        if len(rows) == acc.shape[0]:
            np.minimum(acc, t_in, out=acc)
        else:
            sub = acc[rows]
            np.minimum(sub, t_in, out=sub)
            acc[rows] = sub


def _nearest_wins(rays: np.ndarray, max_range: float) -> np.ndarray:
    """Keep each ray's nearest channel (ties: goal, human, obstacle), max_range elsewhere; scale to [0,1]."""
    goal, human, obstacle = rays[:, 0], rays[:, 1], rays[:, 2]
    goal_wins = goal <= np.minimum(human, obstacle)
    human_wins = (human <= obstacle) & ~goal_wins
    far = np.float32(max_range)
    np.copyto(goal, far, where=~goal_wins)
    np.copyto(human, far, where=~human_wins)
    np.copyto(obstacle, far, where=goal_wins | human_wins)
    np.minimum(rays, far, out=rays)
    rays /= far  # division, not a reciprocal product, so max_range maps to exactly 1
    return rays
