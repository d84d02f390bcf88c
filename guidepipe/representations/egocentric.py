"""Egocentric: vectors from the robot to everything else, scaled by the map size, plus leash tension.

Features (float32, ``5 + 5 * max_obstacles``): ``(human - robot)``, ``(goal - robot)``, then per
obstacle slot ``(centre - robot, half width, half height)``, each divided by ``(width, height)``;
then the slot mask (1 real, 0 padding); then the leash tension ``|robot - human| / leash``
(1 = taut). Padding slots are zeros. Values lie in [-1, 1] (tension in [0, 1]), up to a step beyond
where the human's colliding step into the border ends a game. Like the paper's
relative position vectors, it holds no distance to the map border.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import State
from guidepipe.representations.base import Reach, Representation, pack_obstacles


class Egocentric(Representation):
    name = "egocentric"
    uses = ("max_obstacles",)
    geometry_fields = ("width", "height", "leash")
    layout = (
        "human - robot, goal - robot, per slot (centre - robot, half w, half h), / (width, height); "
        "slot mask; |robot - human| / leash"
    )

    def frame_shape(self) -> tuple[int, ...]:
        return (5 + 5 * self.options.max_obstacles,)

    def frame_bounds(self, reach: Reach) -> tuple[np.ndarray, np.ndarray]:
        k, size = self.options.max_obstacles, reach.span
        offset = np.tile(reach.player / size, 2)  # human - robot, goal - robot
        centre = (reach.player + reach.side / 2) / size  # an obstacle's centre - robot
        slot_low = np.tile(np.concatenate([-centre, [0.0, 0.0]]), k)
        slot_high = np.tile(np.concatenate([centre, reach.side / 2 / size]), k)
        tension = np.hypot(*(reach.player + reach.step)) / self.geometry.leash  # the leash keeps it near 1
        low = np.concatenate([-offset, slot_low, np.zeros(k), [0.0]])
        high = np.concatenate([offset, slot_high, np.ones(k), [tension]])
        return low, high

    def frame_features(self, state: State) -> np.ndarray:
        size = np.array([self.geometry.width, self.geometry.height])
        robot = np.asarray(state.robot, dtype=np.float64)
        human = np.asarray(state.human, dtype=np.float64)
        rects, mask = pack_obstacles(state, self.options.max_obstacles)
        half = rects[..., 2:] / 2.0
        centre = rects[..., :2] + half - robot[:, None, :]
        slots = np.concatenate([centre, half], axis=-1) / np.tile(size, 2)
        slots[~mask] = 0.0
        tension = np.linalg.norm(robot - human, axis=1, keepdims=True) / self.geometry.leash
        parts = [
            (human - robot) / size,
            (np.asarray(state.goal) - robot) / size,
            slots.reshape(robot.shape[0], -1),
            mask.astype(np.float64),
            tension,
        ]
        return np.concatenate(parts, axis=1).astype(np.float32)
