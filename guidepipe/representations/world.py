"""World: absolute positions of everything, scaled by the map size (the paper's "world" positions array).

Features (float32, ``6 + 5 * max_obstacles``): robot, human and goal ``(x / width, y / height)``,
then per obstacle slot ``(x / width, y / height, w / width, h / height)`` (top-left corner and
size), then the slot mask (1 real, 0 padding). Real obstacles fill the first slots in their
order; padding slots are zeros. Values lie in [0, 1] for states inside the map (a player's position
up to a step outside it, where the human's colliding step into the border ends a game).
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import State
from guidepipe.representations.base import Reach, Representation, pack_obstacles


class World(Representation):
    name = "world"
    uses = ("max_obstacles",)
    geometry_fields = ("width", "height")
    layout = "robot xy, human xy, goal xy, obstacles (x, y, w, h) per slot, slot mask; / (width, height)"

    def frame_shape(self) -> tuple[int, ...]:
        return (6 + 5 * self.options.max_obstacles,)

    def frame_bounds(self, reach: Reach) -> tuple[np.ndarray, np.ndarray]:
        k, size = self.options.max_obstacles, reach.span
        players_low, players_high = np.tile(-reach.step / size, 2), np.tile(reach.player / size, 2)
        slot = np.concatenate([reach.span / size, reach.side / size])  # corner, then width and height
        low = np.concatenate([players_low, np.zeros(2 + 5 * k)])
        high = np.concatenate([players_high, reach.span / size, np.tile(slot, k), np.ones(k)])
        return low, high

    def frame_features(self, state: State) -> np.ndarray:
        size = np.array([self.geometry.width, self.geometry.height])
        rects, mask = pack_obstacles(state, self.options.max_obstacles)
        batch = rects.shape[0]
        parts = [
            np.asarray(state.robot) / size,
            np.asarray(state.human) / size,
            np.asarray(state.goal) / size,
            (rects / np.tile(size, 2)).reshape(batch, -1),
            mask.astype(np.float64),
        ]
        return np.concatenate(parts, axis=1).astype(np.float32)
