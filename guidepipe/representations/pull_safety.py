"""Pull safety (``repr.pull_safety``): which leash pulls would walk the human into trouble.

The human answers a taut leash with a run of ``1 + follow_steps`` steps along the pull's dominant
axis, and the scripted expert refuses pulls whose run would reach an obstacle (its pull checks,
guidepipe.agents.scripted): that is where it detours and the learned agents drag the human into an
obstacle's corner (docs/results.md, "The ceiling of imitation here"). Lidar shows obstacles from
the robot; these features say, from the map and the rules, which pulls are safe:

- 4 flags in the action order LEFT, RIGHT, UP, DOWN: a run that way from where the human stands
  keeps 1 unit from every obstacle, stays on the map and ends closer to the goal along the route
  field (the route hint's planner, guidepipe.representations.route);
- 5 flags in the action order LEFT, RIGHT, UP, DOWN, STAY: the robot's move would leave the leash
  taut along an axis that is not safe (the move, as the robot's disc would make it, ignoring bumps).

A pure function of the state and the human's rules in ``params`` (``follow_steps``, ``taut_margin``:
the data's human, kept in the representation's geometry), without the human's hidden follow-run
memory (the expert blind to it scores as well, docs/results.md). Mirrors permute both blocks like
the actions.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env import planning
from guidepipe.env.human import toward
from guidepipe.env.params import DIRECTIONS, N_ACTIONS, STAY, EnvParams, State
from guidepipe.representations.route import fields_for

N_AXES = N_ACTIONS - 1
N_FEATURES = N_AXES + N_ACTIONS
RUN_MARGIN = 1.0  # the scripted expert's run_margin


def safe_axes(params: EnvParams, state: State) -> np.ndarray:
    """(B, 4) bool: a run of ``1 + follow_steps`` human steps along each axis is clear and progresses."""
    gains = planning.follow_run_gains(
        params,
        fields_for(params, state),
        np.asarray(state.human, dtype=np.float64),
        np.asarray(state.obstacles, dtype=np.float64),
        np.asarray(state.obstacle_mask, dtype=bool),
        RUN_MARGIN,
    )
    return gains > 0


def pull_safety(params: EnvParams, state: State) -> np.ndarray:
    """(B, 9) float32: ``safe_axes`` then, per robot move, whether it leaves an unsafe taut leash."""
    safe = safe_axes(params, state)
    human = np.asarray(state.human, dtype=np.float64)
    robot = np.asarray(state.robot, dtype=np.float64)
    unsafe = np.zeros((len(human), N_ACTIONS), dtype=bool)
    for a in range(N_ACTIONS):
        rel = robot + params.step_size * DIRECTIONS[a] - human
        taut = np.einsum("ij,ij->i", rel, rel) >= params.taut_length**2
        axis = toward(rel)
        along_safe = np.take_along_axis(safe, np.minimum(axis, N_AXES - 1)[:, None], 1)[:, 0]
        unsafe[:, a] = taut & ~(along_safe & (axis != STAY))
    return np.concatenate([safe, unsafe], axis=1).astype(np.float32)
