"""Pixel: a top-down RGB render of the whole map at ``pixel_width x pixel_height``, channels first, uint8.

Drawn by ``guidepipe.env.render`` (the pixels of ``render_batch``) (white floor, grey obstacles, green goal region
of ``goal_radius`` with a darker centre, blue leash, red robot, blue human), with the geometry
the representation was built for. Shape ``(3, pixel_height, pixel_width)``, values 0..255.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import State
from guidepipe.env.render import PALETTE, render_labels
from guidepipe.representations.base import Reach, Representation


class Pixel(Representation):
    name = "pixel"
    dtype = np.uint8
    uses = ("pixel_width", "pixel_height")
    geometry_fields = ("width", "height", "radius", "goal_radius")
    layout = "RGB channels first (3, pixel_height, pixel_width), uint8"

    def _setup(self) -> None:
        self._params = self.geometry.env_params()

    def frame_shape(self) -> tuple[int, ...]:
        return (3, self.options.pixel_height, self.options.pixel_width)

    def frame_bounds(self, reach: Reach) -> tuple[np.ndarray, np.ndarray]:
        size = int(np.prod(self.frame_shape()))
        return np.zeros(size), np.full(size, 255)

    def frame_features(self, state: State) -> np.ndarray:
        labels = render_labels(self._params, state, self.options.pixel_width, self.options.pixel_height)
        # The palette lookup channel by channel writes channels-first directly (same pixels as render_batch).
        return np.stack([np.take(PALETTE[:, c], labels) for c in range(3)], axis=1)
