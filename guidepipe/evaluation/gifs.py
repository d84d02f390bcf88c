"""GIFs of single episodes, rendered from a rollout's trajectories."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from guidepipe.env.core import reset
from guidepipe.env.params import State
from guidepipe.env.render import PALETTE, render, render_labels, write_indexed_gif
from guidepipe.evaluation.rollout import Rollout, Suite


def _frame_states(suite: Suite, rollout: Rollout, game: int, every: int) -> State:
    """Game ``game`` at every ``every``-th step and the last one, as one batch of states."""
    m = suite.maps.select(slice(game, game + 1))
    end = int(rollout.steps[game])
    steps = np.array([*range(0, end, every), end])
    state = reset(
        *(np.repeat(a, len(steps), axis=0) for a in (m.start, m.goal, m.obstacles, m.obstacle_mask))
    )
    return replace(state, robot=rollout.robot[steps, game], human=rollout.human[steps, game])


def episode_frames(suite: Suite, rollout: Rollout, game: int, every: int = 2) -> list[np.ndarray]:
    """RGB frames of game ``game``: every ``every``-th step and the last one."""
    states = _frame_states(suite, rollout, game, every)
    return [render(suite.params, states, i) for i in range(states.batch_size)]


def episode_gif(suite: Suite, rollout: Rollout, game: int, path: Path, every: int = 2) -> Path:
    """The GIF of ``episode_frames``, drawn as palette labels (no colour quantisation)."""
    p = suite.params
    labels = render_labels(p, _frame_states(suite, rollout, game, every), round(p.width), round(p.height))
    return write_indexed_gif(labels, PALETTE, path)
