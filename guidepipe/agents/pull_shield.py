"""The pull shield (``agent.pull_shield``): a learned agent does not play a robot move whose taut
leash would start the human on a follow run into trouble, unless every move would.

The learned agents' main loss on maps with obstacles is the follow run (docs/results.md, "The ceiling
of imitation here"): the human answers a taut leash with ``1 + follow_steps`` steps along the pull's
dominant axis, and the policy pulls toward an obstacle where the scripted expert's pull checks make it
detour. The pull flags (``repr.pull_safety``) show the policy which pulls are unsafe; it still samples
them now and then. The shield takes those moves out of ``pi`` and renormalises: the same test as the
flags (guidepipe.representations.pull_safety), on the env's own rules, for any representation.

What it assumes, like lookahead (``NAME+plan``): the robot knows the rules and the human's follow run
at inference, which the paper's learned agents do not; it is opt-in. Unlike lookahead it simulates
nothing: one test per move and step, about a third of the default features' time per state.
"""

from __future__ import annotations

import numpy as np

from guidepipe.env.params import EnvParams, State
from guidepipe.representations.pull_safety import N_AXES, pull_safety


def unsafe_moves(params: EnvParams, state: State) -> np.ndarray:
    """(B, 5) bool: the robot moves the shield takes out, in action order; none where all five are
    unsafe (the policy then chooses among them as it would)."""
    unsafe = pull_safety(params, state)[:, N_AXES:] > 0.5
    return unsafe & ~unsafe.all(axis=1, keepdims=True)


def shield(probs: np.ndarray, unsafe: np.ndarray) -> np.ndarray:
    """``probs`` (B, 5) with the ``unsafe`` moves at zero, renormalised per row. Rows with nothing to
    take out are returned bit for bit, and so is a row whose whole mass sat on unsafe moves
    (probabilities that underflowed to 0 elsewhere)."""
    kept = np.where(unsafe, 0.0, probs)
    total = kept.sum(axis=1)
    rows = unsafe.any(axis=1) & (total > 0)
    out = np.array(probs, dtype=np.float64, copy=True)
    out[rows] = kept[rows] / total[rows, None]
    return out
