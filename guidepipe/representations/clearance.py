"""Human clearance (``repr.human_clearance``): how far the human can walk along each axis before a collision.

The human moves along the axes (its own random steps and its answers to the leash), and a collision
ends the game, so the free run left, right, up and down from where the human stands is what
decides whether a random step or a pull is dangerous. The robot-centred lidar shows obstacles
as seen from the robot, up to 50 units away from the human and occluded by it; these four numbers
say it from the human's side. Exact for the env's rules: the human's disc (``radius``) touching a
rectangle's interior, or its centre passing ``wall_margin`` from the border.

Features ``(B, 4)`` float32 in the action order LEFT, RIGHT, UP, DOWN, divided by ``max_range``
and capped at 1.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import State

N_FEATURES = 4


def human_clearance(
    state: State, radius: float, wall_margin: float, width: float, height: float, max_range: float
) -> np.ndarray:
    hx, hy = (np.asarray(state.human, dtype=np.float64)[:, i : i + 1] for i in (0, 1))
    rects = np.asarray(state.obstacles, dtype=np.float64)
    mask = np.asarray(state.obstacle_mask, dtype=bool)
    x0, y0 = rects[..., 0], rects[..., 1]
    x1, y1 = x0 + rects[..., 2], y0 + rects[..., 3]
    gap_y = np.maximum(np.maximum(y0 - hy, hy - y1), 0.0)  # across-distance for horizontal moves
    gap_x = np.maximum(np.maximum(x0 - hx, hx - x1), 0.0)  # across-distance for vertical moves
    # (near face ahead, far face ahead, across gap, distance to the wall) per direction
    directions = (
        (hx - x1, hx - x0, gap_y, hx[:, 0] - wall_margin),  # LEFT
        (x0 - hx, x1 - hx, gap_y, width - wall_margin - hx[:, 0]),  # RIGHT
        (hy - y1, hy - y0, gap_x, hy[:, 0] - wall_margin),  # UP
        (y0 - hy, y1 - hy, gap_x, height - wall_margin - hy[:, 0]),  # DOWN
    )
    out = np.empty((len(hx), N_FEATURES), dtype=np.float64)
    for k, (near, far, across, wall) in enumerate(directions):
        # A disc whose centre passes ``across`` from the face first touches it sqrt(r^2 - across^2) early.
        lane = mask & (across < radius) & (far + radius > 0)
        free = np.where(lane, near - np.sqrt(np.maximum(radius * radius - across * across, 0.0)), np.inf)
        out[:, k] = np.minimum(free.min(axis=1, initial=np.inf), wall)
    return (np.clip(out, 0.0, max_range) / max_range).astype(np.float32)
