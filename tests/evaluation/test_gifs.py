"""Episode GIFs: the palette-label path shows exactly the rendered RGB frames."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np

from guidepipe.agents.baseline import BaselineAgent
from guidepipe.env.params import EnvParams
from guidepipe.evaluation.gifs import episode_frames, episode_gif
from guidepipe.evaluation.rollout import make_suite, play


def test_episode_gif_decodes_to_the_rendered_frames(tmp_path):
    suite = make_suite(EnvParams(max_steps=40), 1, games=3, seed=5)
    rollout = play(BaselineAgent(), suite)
    path = episode_gif(suite, rollout, 1, tmp_path / "game.gif")
    frames = np.stack(episode_frames(suite, rollout, 1))
    back = iio.imread(path, index=None)[..., :3]
    # Pillow merges consecutive identical frames, so compare the distinct ones in order
    distinct = frames[np.r_[True, np.any(frames[1:] != frames[:-1], axis=(1, 2, 3))]]
    np.testing.assert_array_equal(back, distinct)
